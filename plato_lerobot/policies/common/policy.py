"""The behaviour PLATO, Play-LMP and Play-GCBC share: training loop hooks and test-time cadence.

A subclass says how a batch of training windows is drawn (:meth:`PlayPolicy.draw`) and what
the prior sees; everything else is here:

* training (``forward``): windows come from the in-memory sampler built from the dataset on
  disk (``dataset_meta`` from lerobot-train), not from the frames LeRobot loaded. The anchors
  ``batch["index"]`` only seed the draw (windows, goals and the reparameterisation noise): LeRobot's ``EpisodeAwareSampler`` order is a pure
  function of (seed, epoch, step), so the draws are deterministic under ``--seed``, resume
  exactly with ``--resume=true`` and differ between ranks of a multi-process run;
* test time (docs/reference.md, 'Test time'): every ``replan_horizon`` steps z is set to the prior mean
  and every ``flush_horizon`` steps (default: the same) the policy GRU state is zeroed; the goal seen at
  the first step after ``reset()`` is kept for the episode.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from torch import Tensor

from plato_lerobot.features import ACTION, OBS_ENV_STATE, OBS_GOAL, OBS_STATE
from plato_lerobot.policies.common.batching import NormalisedFrames, Windows, clip_inputs
from plato_lerobot.policies.common.config import PlayConfig
from plato_lerobot.policies.common.finite import require_finite_loss
from plato_lerobot.policies.common.networks import (
    PosteriorEncoder,
    PriorEncoder,
    RecurrentPolicy,
    kl_per_sample,
    l1_per_step,
    waypoint_head,
)
from plato_lerobot.policies.common.noise import gaussian
from plato_lerobot.policies.common.processing import POSE_AXES, normalising_stats, pose_pairs, stay_action_map
from plato_lerobot.policies.common.sampler import PlayFrames, require_segmented
from plato_lerobot.policies.common.world_layout import check_training_env

DIVERGED_FIX = (
    "If the data are finite (the sampler checks them), the run diverged: lower --policy.optimizer_lr, or "
    "clamp outlier inputs with --policy.input_clip=10 (docs/training.md, 'KL spikes in 3D')."
)


@dataclass
class TrainingSample:
    """One training batch: the main window (tau^(i) or tau) and PLATO's pre-interaction window."""

    main: Windows
    pre: Windows | None = None
    noise: Tensor | None = None  # (B, |z|) standard normal of the reparameterised z
    rng: np.random.Generator | None = None  # draws the masked-input dropout of this batch


def flush_subnormals() -> None:
    """Compute float32 subnormals as zero in this (training) process.

    Some weights get an exactly zero gradient by design: the posterior reads the bi-GRU's output at
    the last time index, where the reverse direction of the top layer has only seen its zero start
    state, so that layer's ``weight_hh_reverse`` never learns (the released read-out); dead ReLUs of
    the prior's MLP do the same. Adam's first moment of such a weight decays as 0.9^t and is
    subnormal after ~800 steps. On x86 CPUs every operation on a subnormal is assisted in microcode:
    at step 3,000 of PLATO on Block2D, 72k of 1.7M Adam values were subnormal and a step took 3.2x
    as long as with them flushed to zero (docs/training.md, "Subnormal numbers"). Values below
    1.2e-38 do not change what the networks learn.
    """
    torch.set_flush_denormal(True)


class PlayPolicy(PreTrainedPolicy):
    """Goal-conditioned recurrent policy, optionally with a latent plan z (the LMP family)."""

    config_class = PlayConfig
    name = "play"

    def __init__(self, config: PlayConfig, dataset_stats=None, dataset_meta=None, **kwargs):
        super().__init__(config)
        if dataset_meta is not None:
            require_segmented(dataset_meta.features, dataset_meta.root, dataset_meta.repo_id)
            check_training_env(dataset_meta)  # the world it evaluates in is the dataset's, before any step
        config.validate_features()
        self.config = config
        self.latent_dim = getattr(config, "latent_dim", 0)
        robot, objects, goal = config.robot_dim, config.object_dim, config.goal_dim
        self.head = waypoint_head(
            config.action_head, config.action_dim, config.action_components, config.action_mixture_scale
        )
        self.policy = RecurrentPolicy(
            robot + objects + goal + self.latent_dim,
            config.policy_hidden_size,
            config.policy_head_size,
            config.policy_head_layers,
            self.head.out_dim,
        )
        if self.latent_dim:
            prior_in = (robot if self.prior_sees_robot else 0) + objects + goal
            self.prior = PriorEncoder(prior_in, config.prior_width, self.latent_dim)
            self.posterior = PosteriorEncoder(robot + objects, config.posterior_hidden_size, self.latent_dim)
        if config.residual_pose:  # filled from the training data's statistics, saved with the checkpoint
            self.register_buffer("stay_matrix", torch.zeros(config.action_dim, robot))
            self.register_buffer("stay_offset", torch.zeros(config.action_dim))
        self.frames: NormalisedFrames | None = None
        if dataset_meta is not None:
            self.frames, self.sampler = self.build_training_data(dataset_meta, dataset_stats)
        robot_mask, object_mask = config.policy_input_masks()
        self.register_buffer(
            "input_mask", 1.0 - torch.tensor(robot_mask + object_mask, dtype=torch.float32), persistent=False
        )
        # set_seed(cfg.seed) runs before the policy is made, in fresh and resumed runs alike.
        self._seed = torch.initial_seed()
        self._fallback_rng = np.random.default_rng(self._seed)
        self.reset()

    # --- subclass hooks ------------------------------------------------------------------

    prior_sees_robot = True  # LMP's prior sees the full first state; PLATO's only objects

    def make_sampler(self, frames: PlayFrames):
        raise NotImplementedError

    def draw(self, rng: np.random.Generator, batch_size: int) -> TrainingSample:
        raise NotImplementedError

    # --- training ------------------------------------------------------------------------

    def build_training_data(self, dataset_meta, dataset_stats) -> tuple[NormalisedFrames, object]:
        """Read the segmented dataset on disk and make the sampler (never part of a checkpoint)."""
        flush_subnormals()
        frames = PlayFrames.from_root(dataset_meta.root, dataset_meta.features, dataset_meta.repo_id)
        stats = normalising_stats(
            dataset_stats if dataset_stats is not None else dataset_meta.stats, self.config.goal_statistics
        )
        self.config.goal_names = dataset_meta.features.get(OBS_GOAL, {}).get("names")
        self.config.robot_names = dataset_meta.features[OBS_STATE].get("names")
        self.config.object_names = dataset_meta.features[OBS_ENV_STATE].get("names")
        if self.config.residual_pose:
            self.set_stay_action(dataset_meta.features[ACTION].get("names"), stats)
        return NormalisedFrames(frames, self.config, stats), self.make_sampler(frames)

    def set_stay_action(self, action_names: list[str] | None, stats: dict) -> None:
        """Fill ``stay_matrix`` / ``stay_offset`` (``residual_pose``) from the feature names and statistics."""
        pairs = pose_pairs(self.config.robot_names or [], action_names or [])
        if not pairs:
            raise ValueError(
                f"residual_pose needs waypoint entries target_<axis> that mirror robot pose entries <axis> or "
                f"ee_<axis> ({', '.join(POSE_AXES)}); the dataset's names are {OBS_STATE} {self.config.robot_names} "
                f"and {ACTION} {action_names}. Train without --policy.residual_pose."
            )
        robot_mask, _ = self.config.policy_input_masks()
        if hidden := [self.config.robot_names[i] for _, i in pairs if robot_mask[i]]:
            raise ValueError(
                f"residual_pose adds the robot's pose to the policy's output, but masked_policy_inputs hides "
                f"{hidden} from the policy: unmask them or train without --policy.residual_pose."
            )
        matrix, offset = stay_action_map(pairs, stats, self.config.robot_dim, self.config.action_dim)
        self.stay_matrix.copy_(matrix)
        self.stay_offset.copy_(offset)

    def with_residual_pose(self, predicted: Tensor, robot: Tensor) -> Tensor:
        """``predicted`` plus the waypoint at the robot's current pose where ``residual_pose`` (both normalised)."""
        if not self.config.residual_pose:
            return predicted
        return predicted + robot @ self.stay_matrix.T + self.stay_offset

    def get_optim_params(self) -> dict:
        return self.parameters()

    def forward(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict]:
        """Loss on a freshly drawn batch of windows: ``windows_per_frame`` per frame LeRobot loaded."""
        if self.frames is None:
            raise RuntimeError(
                f"{self.name} trains from its own sampler over the segmented dataset: construct it with "
                "dataset_meta (lerobot-train does) to train."
            )
        started = time.perf_counter()
        anchors = batch.get("index")
        frames = len(anchors) if anchors is not None else len(next(iter(batch.values())))
        batch_size = frames * self.config.windows_per_frame
        self.frames.to(next(self.parameters()).device)
        rng = self._batch_rng(anchors)
        sample = self.draw(rng, batch_size)
        sample.rng = rng
        if self.config.state_noise_std > 0.0 and self.config.state_noise_keys:
            sample.main = self.noisy(sample.main, rng)
            sample.pre = None if sample.pre is None else self.noisy(sample.pre, rng)
        if self.latent_dim:
            noise = rng.standard_normal((batch_size, self.latent_dim), dtype=np.float32)
            sample.noise = torch.from_numpy(noise).to(sample.main.goal.device)
        sample_s = time.perf_counter() - started
        per_sample, info = self.loss(sample)
        require_finite_loss(per_sample, info, self.name, DIVERGED_FIX)
        info["sample_s"] = sample_s
        if reduction == "none":
            return per_sample, info
        return per_sample.mean(), info

    def noisy(self, windows: Windows, rng: np.random.Generator) -> Windows:
        """``windows`` with Gaussian noise (``state_noise_std``) on the normalised ``state_noise_keys``."""
        std, keys = self.config.state_noise_std, self.config.state_noise_keys
        parts = {OBS_STATE: windows.robot, OBS_ENV_STATE: windows.objects, OBS_GOAL: windows.goal}
        parts = {key: value + gaussian(value, std, rng) if key in keys else value for key, value in parts.items()}
        return replace(windows, robot=parts[OBS_STATE], objects=parts[OBS_ENV_STATE], goal=parts[OBS_GOAL])

    def loss(self, sample: TrainingSample) -> tuple[Tensor, dict]:
        """Per-sample L1(main) [+ alpha L1(pre)] [+ beta KL] (docs/reference.md, 'Losses'), and loggable parts.

        With ``action_head=mixture`` each L1 term is the mixture's loss; ``l1`` / ``l1_pre`` log the
        L1 of the action the policy would take, for either head.
        """
        z, info = None, {}
        total = torch.zeros(len(sample.main.goal), device=sample.main.goal.device)
        if self.latent_dim:
            posterior = self.posterior(self.posterior_input(sample))
            first = sample.main
            prior = self.prior(self.prior_input(first.robot[:, 0], first.objects[:, 0], first.goal))
            z = posterior.mean + posterior.stddev * sample.noise  # one z per sample, shared by both windows
            kl = kl_per_sample(posterior, prior)
            total = total + self.config.beta * kl
            info["kl"] = kl.mean().item()
        main, info["l1"] = self.action_loss(sample.main, z, sample.rng)
        total = total + main
        if sample.pre is not None:
            pre, info["l1_pre"] = self.action_loss(sample.pre, z, sample.rng)
            total = total + self.config.pre_interaction_weight * pre
        return total, info

    def posterior_input(self, sample: TrainingSample) -> Tensor:
        return sample.main.states

    def action_loss(
        self, windows: Windows, z: Tensor | None, rng: np.random.Generator | None = None
    ) -> tuple[Tensor, float]:
        """Per-sample action loss over the first H - 1 steps, and the batch mean of the L1 of the
        actions the policy would take, averaged the same way (for the L1 head, the loss itself).

        The L1 head's loss is the mean |a_hat - a| over the action dims (the mixture head's:
        :class:`.networks.WaypointMixture`). With ``changepoint_weight`` w != 1 the steps are
        averaged with weight w on the frames whose action changes (see ``Windows``) and 1 elsewhere.
        """
        steps = windows.robot.shape[1] - 1
        goal = windows.goal[:, None].expand(-1, steps, -1)
        states = self.masked_states(windows.robot[:, :steps], windows.objects[:, :steps], rng)
        parts = [states, goal] + ([z[:, None].expand(-1, steps, -1)] if z is not None else [])
        out, _ = self.policy(torch.cat(parts, dim=-1))
        out = self.with_residual_pose(out, windows.robot[:, :steps])  # the L1 head only (the config refuses both)
        target = windows.action[:, :steps]
        loss = self.over_steps(self.head.loss(out, target), windows)
        if self.config.action_head == "l1":
            return loss, loss.mean().item()
        taken = l1_per_step(self.head.action(out).detach(), target)
        return loss, self.over_steps(taken, windows).mean().item()

    def over_steps(self, per_step: Tensor, windows: Windows) -> Tensor:
        """(B, H - 1) -> (B,): the mean over steps, with ``changepoint_weight`` on the changepoint frames."""
        if self.config.changepoint_weight == 1.0:
            return per_step.mean(dim=1)
        weight = 1.0 + (self.config.changepoint_weight - 1.0) * windows.changepoint[:, : per_step.shape[1]].float()
        return (weight * per_step).sum(dim=1) / weight.sum(dim=1)

    def masked_states(self, robot: Tensor, objects: Tensor, rng: np.random.Generator | None = None) -> Tensor:
        """(robot, objects) as the policy network sees them: ``masked_policy_inputs`` set to 0.

        With ``masked_input_dropout`` p > 0 they are hidden in a random fraction p of the
        training frames (``rng`` given) and shown at test time (``rng`` None).
        """
        states = torch.cat([robot, objects], dim=-1)
        if not self.config.masked_policy_inputs:
            return states
        p = self.config.masked_input_dropout
        if p == 0.0:
            return states * self.input_mask
        if rng is None:
            return states
        dropped = torch.from_numpy(rng.random(states.shape[:-1], dtype=np.float32) < p).to(states.device)
        return torch.where(dropped[..., None], states * self.input_mask, states)

    def prior_input(self, robot: Tensor, objects: Tensor, goal: Tensor) -> Tensor:
        parts = [robot, objects, goal] if self.prior_sees_robot else [objects, goal]
        return torch.cat(parts, dim=-1)

    def _batch_rng(self, anchors: Tensor | None) -> np.random.Generator:
        if anchors is None:
            return self._fallback_rng
        return np.random.default_rng([self._seed, *anchors.reshape(-1).tolist()])

    # --- the Hub -------------------------------------------------------------------------

    def generate_model_card(self, dataset_repo_id, model_type, license, tags, cfg=None, dataset_meta=None):
        """PLATO's model card instead of LeRobot's generic one (``push_model_to_hub`` writes it as README.md).

        The method, the paper and its BibTeX, the training dataset, the world and the commands that
        work with it (``lerobot-eval --env.type=plato_<world>``, loading in Python): see
        :mod:`.model_card`. Checked by the Hub's card validation as LeRobot's card is, except offline.
        """
        from huggingface_hub import constants

        from plato_lerobot.policies.common.model_card import build_model_card

        card = build_model_card(self, dataset_repo_id, model_type, license, tags, cfg=cfg, dataset_meta=dataset_meta)
        if not constants.HF_HUB_OFFLINE:
            card.validate()
        return card

    # --- test time -----------------------------------------------------------------------

    def reset(self):
        """Forget the plan, the GRU state, the step count and the episode's goal."""
        self._plan: Tensor | None = None
        self._hidden: Tensor | None = None
        self._goal: Tensor | None = None
        self._step = 0
        self._fixed_plan: Tensor | None = None

    def fix_plan(self, plan: Tensor) -> None:
        """Use ``plan`` (B, |z|) instead of the prior's mean until the next ``reset()``.

        For diagnostics: rolling out with the posterior's z of a demonstration separates a weak
        prior from a policy that cannot act on a good plan (``plato-diagnose``).
        """
        self._fixed_plan = plan

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        """(B, 1, action_dim): one closed-loop step (the policy is recurrent, its chunk is 1).

        It advances the episode state exactly like :meth:`select_action`.
        """
        robot, objects, goal = self._observation(batch)
        if self._step % self.config.gru_reset_every == 0:
            self._hidden = None
        if self._step % self.config.replan_horizon == 0 and self.latent_dim:
            prior_mean = self.prior(self.prior_input(robot, objects, goal)).mean
            self._plan = prior_mean if self._fixed_plan is None else self._fixed_plan
        parts = [self.masked_states(robot, objects), goal] + ([self._plan] if self.latent_dim else [])
        out, self._hidden = self.policy(torch.cat(parts, dim=-1)[:, None], self._hidden)
        self._step += 1
        return self.head.action(self.with_residual_pose(out, robot[:, None]))

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        """The normalised waypoint action (B, action_dim) for the current step."""
        return self.predict_action_chunk(batch)[:, 0]

    def _observation(self, batch: dict[str, Tensor]) -> tuple[Tensor, Tensor, Tensor]:
        """Robot state, object state and the episode's goal, batched, with layout checks."""
        for key in (OBS_STATE, OBS_ENV_STATE, OBS_GOAL):
            if key not in batch:
                raise KeyError(
                    f"{self.name} needs '{key}' in the observation (the world's goal arrives as '{OBS_GOAL}')."
                )
        bound = self.config.input_clip
        robot, objects = clip_inputs(batch[OBS_STATE], bound), clip_inputs(batch[OBS_ENV_STATE], bound)
        if self._goal is None:
            goal = clip_inputs(batch[OBS_GOAL], bound)
            self._goal = goal.expand(robot.shape[0], -1) if goal.dim() == 1 else goal
        self._check_widths({OBS_STATE: robot, OBS_ENV_STATE: objects, OBS_GOAL: self._goal})
        return robot, objects, self._goal

    def _check_widths(self, values: dict[str, Tensor]) -> None:
        expected = {
            OBS_STATE: self.config.robot_dim,
            OBS_ENV_STATE: self.config.object_dim,
            OBS_GOAL: self.config.goal_dim,
        }
        wrong = {key: value.shape[-1] for key, value in values.items() if value.shape[-1] != expected[key]}
        if wrong:
            names = self.config.goal_names
            layout = f" (trained goal layout: {names})" if names else ""
            raise ValueError(
                f"the world's observation layout differs from the dataset the policy was trained on: got widths "
                f"{wrong}, expected { {key: expected[key] for key in wrong} }{layout}."
            )
