"""What ``gc_act`` and ``gc_diffusion`` add to LeRobot's own ACT and Diffusion Policy: a goal.

Both LeRobot policies read ``observation.state`` and ``observation.environment_state`` (and
images); neither has a goal input. Here the goal reaches them as part of the object state:

* :class:`AppendGoalStep`, a processor step after normalisation, replaces
  ``observation.environment_state`` (o entries) by ``[environment_state, goal]`` (o + g) and drops
  ``observation.goal``. It is saved in the checkpoint's ``policy_preprocessor.json``, so
  ``lerobot-train`` (the segmented dataset's ``observation.goal`` column) and ``lerobot-eval`` /
  a notebook (the world's ``goal`` observation) feed the network the same way, and the dataset is
  not copied. The goal is normalised with the object state's statistics (``goal_statistics``,
  as the play policies; docs/training.md, "Goal statistics").
* ``GoalConditioning`` (config mixin, :mod:`.goal_config`) keeps ``input_features`` as the dataset has them
  (what the processors normalise) and reports ``env_state_feature`` with the width o + g: the
  property both LeRobot models read to size their object-state input layer.
* :class:`GoalConditionedTraining` (policy mixin) chooses the *training* goal
  (``goal_source``) and adds the optional training noise (:mod:`.noise`) before LeRobot's
  ``forward``.

Training goal (``--policy.goal_source``):

* ``hindsight`` (default): Play-GCBC's relabelling rule. Play-GCBC trains on H-step windows
  (H = 20 in Block2D) with the window's last frame as goal, so a frame at window position j
  (0 <= j <= H - 2) is trained toward the state H - 1 - j steps later. Here the anchor frame t
  gets the object state of frame ``min(t + k, last frame of its episode)`` with k uniform in
  ``[1, hindsight_horizon - 1]``: the same distribution of goal offsets, so the comparison with
  Play-GCBC isolates the architecture (chunked transformer / diffusion against a GRU). The
  policy reads the offsets from the dataset's parquet files (episode bounds and object states
  only) when lerobot-train builds it; nothing of it is saved.
* ``dataset``: the segmented dataset's ``observation.goal`` column as it is (``plato-segment``:
  frames of an interaction get a state from its post-interaction, PLATO's paper goal; other
  frames their episode's last frame, often hundreds of steps away). ``plato-segment`` draws one
  goal per frame, so with Diffusion's two observation frames the current frame's goal is used for
  both (a world's goal is constant over an episode).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from lerobot.configs import PipelineFeatureType, PolicyFeature
from lerobot.processor import (
    NormalizerProcessorStep,
    ObservationProcessorStep,
    ProcessorStepRegistry,
    TransitionKey,
    create_transition,
)
from torch import Tensor

from plato_lerobot.datasets.integrity import NonFiniteDataError, non_finite_message
from plato_lerobot.features import ACTION, INTERACTION_END, INTERACTION_START, OBS_ENV_STATE, OBS_GOAL, OBS_STATE
from plato_lerobot.policies.common.chunks import MemoryChunks
from plato_lerobot.policies.common.noise import gaussian
from plato_lerobot.policies.common.processing import normalising_stats
from plato_lerobot.policies.common.sampler import mid_contact_goals

GC_DIVERGED_FIX = (
    "If the data are finite (the goal sampler checks them), the run diverged: lower --policy.optimizer_lr."
)


@ProcessorStepRegistry.register(name="plato_append_goal_to_environment_state")
@dataclass
class AppendGoalStep(ObservationProcessorStep):
    """``observation.environment_state`` <- ``[environment_state, goal]``; ``observation.goal`` removed.

    A goal with fewer dimensions than the object state (a single world's 1-D goal next to a
    batched object state, as LeRobot's batch step leaves it) is broadcast over the leading ones.
    """

    goal_key: str = OBS_GOAL
    env_key: str = OBS_ENV_STATE

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        if self.goal_key not in observation:
            raise KeyError(
                f"a goal-conditioned policy needs '{self.goal_key}' in the observation (a segmented dataset's "
                f"column, or a PLATO world's 'goal' observation); got {sorted(observation)}."
            )
        if self.env_key not in observation:
            raise KeyError(f"a goal-conditioned policy needs '{self.env_key}' in the observation.")
        goal = torch.as_tensor(observation.pop(self.goal_key))
        objects = torch.as_tensor(observation[self.env_key])
        goal = goal.to(device=objects.device, dtype=objects.dtype)
        if goal.dim() < objects.dim():
            goal = goal.expand(*objects.shape[:-1], goal.shape[-1])
        observation[self.env_key] = torch.cat([objects, goal], dim=-1)
        return observation

    def get_config(self) -> dict[str, Any]:
        return {"goal_key": self.goal_key, "env_key": self.env_key}

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        observation = dict(features.get(PipelineFeatureType.OBSERVATION, {}))
        goal, objects = observation.pop(self.goal_key, None), observation.get(self.env_key)
        if goal is not None and objects is not None:
            observation[self.env_key] = PolicyFeature(objects.type, (objects.shape[0] + goal.shape[0],))
        return {**features, PipelineFeatureType.OBSERVATION: observation}


@ProcessorStepRegistry.register(name="plato_mask_policy_inputs")
@dataclass
class MaskInputsStep(ObservationProcessorStep):
    """Set the entries ``masked_policy_inputs`` names to 0 (the normalised mean), after normalisation.

    ``entries`` maps an observation key to the indices hidden in its last dimension; saved in the
    checkpoint's ``policy_preprocessor.json``, so evaluation hides what training hid.
    """

    entries: dict[str, list[int]]

    def observation(self, observation: dict[str, Any]) -> dict[str, Any]:
        return masked_inputs(observation, self.entries)

    def get_config(self) -> dict[str, Any]:
        return {"entries": self.entries}

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return features


def masked_inputs(observation: dict[str, Any], entries: dict[str, list[int]]) -> dict[str, Any]:
    """``observation`` with ``entries`` (key -> indices of its last dimension) set to 0; the rest shared."""
    observation = dict(observation)
    for key, indices in entries.items():
        value = torch.as_tensor(observation[key]).clone()
        value[..., indices] = 0.0
        observation[key] = value
    return observation


class HindsightGoals:
    """The object state of every frame, normalised as a goal, and each frame's episode end (by global index)."""

    def __init__(self, root: Path | str, config, stats: dict):
        from plato_lerobot.datasets.frames import read_columns

        moves = config.mid_contact_goal != "as_drawn"
        ranges = [INTERACTION_START, INTERACTION_END] if moves else []
        columns, offsets = read_columns(root, ["episode_index", OBS_STATE, OBS_ENV_STATE, ACTION, *ranges])
        episode = columns.pop("episode_index")
        self.last = np.repeat(offsets[1:] - 1, np.diff(offsets)).astype(np.int64)  # each frame's episode end
        bounds = {key: columns.pop(key).astype(np.int64).reshape(-1) for key in ranges}  # index columns, not data
        if problem := non_finite_message(root, columns, episode):
            raise NonFiniteDataError(problem)  # LeRobot's loader would hand these frames to the model as they are
        self.goal_frame = None  # the frame a drawn goal stands for, where mid_contact_goal moves it
        if moves:
            start, end = bounds[INTERACTION_START], bounds[INTERACTION_END]
            self.goal_frame = mid_contact_goals(offsets, start, end, columns[ACTION], config.mid_contact_goal)
        objects = columns[OBS_ENV_STATE].astype(np.float32)
        step = NormalizerProcessorStep(
            features={OBS_GOAL: config.input_features[OBS_GOAL]}, norm_map=config.normalization_mapping, stats=stats
        )
        out = step(create_transition(observation={OBS_GOAL: torch.from_numpy(objects)}))
        self.goals = out[TransitionKey.OBSERVATION][OBS_GOAL]
        self.horizon = config.hindsight_horizon

    def draw(self, anchors: np.ndarray, rng: np.random.Generator) -> Tensor:
        """(B, g) normalised goals: frame min(t + k, episode end), k uniform in [1, H - 1], then moved where
        ``mid_contact_goal`` says."""
        ahead = rng.integers(1, self.horizon, size=len(anchors))
        frame = np.minimum(anchors + ahead, self.last[anchors])
        if self.goal_frame is not None:
            frame = self.goal_frame[frame]
        return self.goals[torch.from_numpy(frame)]


class GoalConditionedTraining:
    """Mixed into ``GCACTPolicy`` / ``GCDiffusionPolicy`` before LeRobot's class: the training goal and noise."""

    def setup_goal_training(self, dataset_meta, dataset_stats) -> None:
        self.hindsight: HindsightGoals | None = None
        self.chunks: MemoryChunks | None = None
        if dataset_meta is not None:
            from plato_lerobot.policies.common.sampler import refuse_episode_selection, require_segmented
            from plato_lerobot.policies.common.world_layout import check_training_env

            require_segmented(dataset_meta.features, dataset_meta.root, dataset_meta.repo_id)
            check_training_env(dataset_meta)  # the world it evaluates in is the dataset's, before any step
            self.config.robot_names = dataset_meta.features[OBS_STATE].get("names")
            self.config.object_names = dataset_meta.features[OBS_ENV_STATE].get("names")
            self.config.masked_entries()  # an unknown masked_policy_inputs name fails here, before any step
            stats = dataset_stats if dataset_stats is not None else dataset_meta.stats
            stats = normalising_stats(stats, self.config.goal_statistics)
            if self.config.goal_source == "hindsight":
                self.hindsight = HindsightGoals(dataset_meta.root, self.config, stats)
            if self.config.chunks_from_memory:
                self.chunks = MemoryChunks(dataset_meta.root, self.config, stats)
            if self.config.windows_per_frame > 1 or self.config.changepoint_weight != 1.0:
                refuse_episode_selection(dataset_meta.root, dataset_meta.repo_id)  # it draws frames of every episode
        # the training batch from memory skips the preprocessor's MaskInputsStep: hide the same entries here
        self.masked = self.config.masked_entries() if self.config.masked_policy_inputs else {}
        # lerobot-train seeds torch before making the policy: draws follow --seed.
        self._seed = torch.initial_seed()
        self._fallback_rng = np.random.default_rng(self._seed)

    def goal_conditioned_batch(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        """The training batch (from memory: :mod:`.chunks`) with the hindsight goal in place of the column's,
        and the noise."""
        hindsight = self.config.goal_source == "hindsight"
        noisy = self.config.state_noise_std > 0.0 and self.config.state_noise_keys
        anchors = batch.get("index")
        if self.config.chunks_from_memory and (self.chunks is None or anchors is None):
            raise RuntimeError(
                f"{self.name} with chunks_from_memory builds its training samples from the dataset on disk: build "
                "it with dataset_meta (lerobot-train does) and batches with 'index', or use "
                "--policy.chunks_from_memory=false."
            )
        if anchors is not None:
            anchors = anchors.detach().cpu().numpy().reshape(-1).astype(np.int64)
            rng = np.random.default_rng([self._seed, *anchors.tolist()])
        else:
            rng = self._fallback_rng
        if self.chunks is not None:
            anchors = self.chunks.draw_anchors(anchors, rng, self.config.windows_per_frame)
            batch = self.chunks.batch(anchors)
        window = batch[OBS_ENV_STATE].dim() == 3  # diffusion: (B, n_obs_steps, o + g)
        if not hindsight and not noisy and not window:
            return masked_inputs(batch, self.masked) if self.masked else batch
        batch = dict(batch)
        o = self.config.object_dim
        state, objects = batch[OBS_STATE], batch[OBS_ENV_STATE].clone()
        if hindsight:
            if self.hindsight is None or anchors is None:
                raise RuntimeError(
                    f"{self.name} with goal_source=hindsight draws training goals from the dataset on disk: build "
                    "it with dataset_meta (lerobot-train does) and batches with 'index', or use "
                    "--policy.goal_source=dataset."
                )
            goal = self.hindsight.draw(anchors, rng).to(device=objects.device, dtype=objects.dtype)
            while goal.dim() < objects.dim():  # diffusion: (B, n_obs_steps, o + g), one goal for all steps
                goal = goal.unsqueeze(1)
            objects[..., o:] = goal
        elif window:  # the dataset column draws a goal per frame: the current frame's for the whole window
            objects[:, :, o:] = objects[:, -1:, o:]
        if noisy:
            std, keys = self.config.state_noise_std, self.config.state_noise_keys
            if OBS_STATE in keys:
                state = state + gaussian(state, std, rng)
            if OBS_ENV_STATE in keys:
                objects[..., :o] += gaussian(objects[..., :o], std, rng)
            if OBS_GOAL in keys:
                objects[..., o:] += gaussian(objects[..., o:], std, rng)
        batch[OBS_STATE], batch[OBS_ENV_STATE] = state, objects
        return masked_inputs(batch, self.masked) if self.masked else batch  # after the noise: hidden stays 0


def make_gc_pre_post_processors(config, dataset_stats: dict | None = None):
    """LeRobot's default pair (rename -> batch -> device -> normalise), then :class:`MaskInputsStep` where
    ``masked_policy_inputs`` hides entries, and :class:`AppendGoalStep` last."""
    from lerobot.processor.factory import make_default_policy_processor_steps, make_policy_processor_pipelines

    stats = normalising_stats(dataset_stats, config.goal_statistics)
    s = make_default_policy_processor_steps(config, stats, normalizer_device=config.device)
    masks = [MaskInputsStep(config.masked_entries())] if config.masked_policy_inputs else []
    return make_policy_processor_pipelines(
        input_steps=[s.rename_observations, s.add_batch_dim, s.to_device, s.normalize, *masks, AppendGoalStep()],
        output_steps=[s.unnormalize, s.to_cpu],
    )
