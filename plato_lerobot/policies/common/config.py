"""Configuration fields shared by PLATO, Play-LMP and Play-GCBC.

Defaults are the paper's Block2D (scripted play) table; the released code's own defaults differ
(docs/reference.md, 'Hyper-parameters'), so every value a run depends on is a documented field here
and saved in ``config.json``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig
from lerobot.optim import AdamConfig

from plato_lerobot.features import ACTION, OBS_ENV_STATE, OBS_GOAL, OBS_STATE
from plato_lerobot.policies.common.noise import DEFAULT_NOISE_KEYS, check_noise_options

REQUIRED_INPUTS = (OBS_STATE, OBS_ENV_STATE, OBS_GOAL)
WINDOW_SAMPLING_MODES = ("released_code", "uniform")
GOAL_STATISTICS = ("object_state", "goal")  # PlayConfig.goal_statistics
GOAL_MODES = ("paper", "released_code")
MID_CONTACT_GOALS = ("as_drawn", "contact_end", "stage_end")  # PlayConfig / GoalConditioning.mid_contact_goal
ACTION_HEADS = ("l1", "mixture")  # PlayConfig.action_head
# The PlayConfig fields that change only how a trained policy acts, not what it learns: an evaluation
# may set them on any checkpoint (benchmarks/ablation.py --test-time).
TEST_TIME_FIELDS = ("replan_horizon", "flush_horizon")


def split_test_time(flags: list[str]) -> tuple[list[str], list[str]]:
    """(training flags, test-time flags) of ``--policy.<field>=<value>`` flags, each in its order.

    A benchmark keeps them apart: changing how a policy acts re-evaluates a checkpoint, it does not retrain it.
    """
    test_time = [f for f in flags if any(f.startswith(f"--policy.{name}=") for name in TEST_TIME_FIELDS)]
    return [f for f in flags if f not in test_time], test_time


def input_masks(entries: list[str], names: dict[str, list[str]], dims: dict[str, int]) -> dict[str, list[bool]]:
    """Per input key, per entry: True where one of ``entries`` (``"<key>.<name>"``) names it.

    ``names`` are the dataset's feature names per key, ``dims`` the widths; the ``masked_policy_inputs``
    field of the play policies and of ``gc_act`` / ``gc_diffusion`` reads the same way.
    """
    masks = {key: [False] * dim for key, dim in dims.items()}
    for entry in entries:
        key, _, name = entry.rpartition(".")
        if key not in names or name not in names[key]:
            raise ValueError(
                f"masked_policy_inputs entry {entry!r} is not '<key>.<name>' with key in {list(names)} and a "
                f"name of the dataset's features: {names}."
            )
        masks[key][names[key].index(name)] = True
    return masks


@dataclass
class PlayConfig(PreTrainedConfig):
    """Fields every play policy has: the window, the recurrent policy, the optimiser, test time.

    Attributes:
        horizon: window length H in steps (10 Hz): Block2D 20, 3D worlds 40 (Block3D-Platforms
            PLATO 30). The policy is trained on the first H - 1 steps of each window (docs/reference.md, 'Losses').
        replan_horizon: at test time the plan (z from the prior mean) is recomputed every this many
            steps (20 for every method as released; docs/reference.md, 'Test time'; Block2D's Play-LMP
            config: 10).
        flush_horizon: at test time the policy GRU state is zeroed every this many steps; None
            (default) is ``replan_horizon``, as released (the released ``flush_horizon``). Block2D's
            PLATO and Play-GCBC configs: 10, each method's best of the same four periods over three
            training seeds (docs/results/block2d_cpu_flush_horizon.md). A test-time setting only:
            ``lerobot-eval --policy.path=CKPT --policy.flush_horizon=N`` applies it to any checkpoint.
            From a zeroed state the policy sees one frame: a gripper half closed at the
            object reads the same whether it is closing or opening (the state holds no gripper velocity).
        policy_hidden_size: hidden size of the 2-layer policy GRU.
        policy_head_size: width of the hidden layers of the MLP after the GRU.
        policy_head_layers: number of hidden layers of that MLP (PLATO / LMP 1, GCBC 2).
        window_sampling: ``released_code`` draws episodes with probability proportional to
            1 / (L - H) (what the paper's baselines used; docs/reference.md, 'Window sampling');
            ``uniform`` makes every H-window of the dataset equally likely. Used by the fixed-window
            methods; episodes of H frames or fewer hold no window and are never drawn.
        goal_names: names of the goal entries, copied from the training dataset's features so that
            a world whose goal layout differs is reported by name.
        robot_names, object_names: names of the ``observation.state`` / ``observation.environment_state``
            entries, copied from the training dataset (they resolve ``masked_policy_inputs``).
        masked_policy_inputs: entries of the robot or object state that the *policy* network does
            not see, as ``"<key>.<name>"`` (e.g. ``"observation.state.vx"``); the encoders still do.
            They are set to 0 after normalisation (the dataset mean). Block2D's ego is kinematic, so
            its velocity is the previous command: with phase-target actions, ``target = pos +
            v (1/KP - dt)`` holds exactly inside a stage and a policy that sees the velocity learns to
            copy it (docs/notes.md, "The copycat problem"); masking it alone does not stop the copying.
        masked_input_dropout: 0 masks those entries always (training and test time); p in (0, 1)
            masks them in a random fraction p of the training frames only and shows them at test time.
        changepoint_weight: loss weight of the frames whose action differs from the previous
            frame's (a stage or an episode starts), relative to 1 for the others. Inside a stage a
            phase target can be copied from the recent motion, so the frames that need the goal and
            the scene are the changepoints (keyframe weighting, Wen et al., ICML 2021). 1 is the
            released code's plain mean; the default 30 and its ablation are in docs/notes.md ("The
            copycat problem").
        mid_contact_goal: where a hindsight goal that falls inside a contact run goes (every sampler:
            PLATO's two windows, Play-LMP's and Play-GCBC's windows; :func:`.sampler.mid_contact_goals`).
            ``as_drawn`` (default) is the released rule, the window's own last frame, which puts 28-52 %
            of PLATO's Block2D goals mid-contact, a median 4-8 frames before the contact ends, where the
            object is caught mid-motion while the labels still push on; ``contact_end`` moves it to the
            first frame after the run; ``stage_end`` to the run's last label switch (where the
            primitive's release or retreat starts), which every Block2D config sets (PLATO 71.4 ->
            78.8 % over three seeds). docs/notes.md, "Goals caught mid-contact".
        goal_statistics: whose statistics normalise the goal. ``object_state`` (default, as the
            released code): ``observation.environment_state``'s, since a goal is an object state;
            ``goal``: ``observation.goal``'s own, i.e. those of the post-interaction states
            plato-segment writes. In the 3D worlds those states are nearly at rest, so their
            velocity entries have standard deviations 20-50x smaller than the play's, and the goals
            the samplers draw (object states anywhere in the play) reach 100 standard deviations:
            PLATO's KL then blew up (docs/training.md, "Goal statistics").
        windows_per_frame: training windows drawn for each frame that LeRobot's DataLoader delivers;
            the networks see ``batch_size x windows_per_frame`` windows (the learning rate goes with
            that number). LeRobot loads every column of every frame of a batch while the policy only
            uses the frames' indices as seeds, which costs a large share of a CPU step;
            ``--batch_size=16 --policy.windows_per_frame=8`` draws 128 windows per step for an
            eighth of the loading (measured in docs/training.md).
        state_noise_std: std of Gaussian noise added to the normalised ``state_noise_keys`` of every
            training window (all its frames, the encoders' inputs included; the action targets never),
            in units of each entry's dataset std (MEAN_STD); 0 (default) disables it. Training only
            (:mod:`plato_lerobot.policies.common.noise`; the world-side counterpart is
            ``--env.object_noise_std``).
        state_noise_keys: which of ``observation.state``, ``observation.environment_state`` and
            ``observation.goal`` get the noise (default: robot and object state).
        input_clip: clamp the normalised robot state, object state and goal to +-input_clip (in units
            of each entry's std) before every network, in training and at evaluation alike; 0
            (default, as released) disables it. A box knocked over in 3D play gives angular
            velocities 160 std out, where the object-only prior's std hits its floor and one window's
            KL reaches 1e14 (docs/training.md, "KL spikes in 3D").
        residual_pose: the policy network predicts each waypoint pose entry (``target_x``, ...,
            ``target_yaw``) as an offset from the robot's current pose (``x`` / ``ee_x``, ...) instead
            of the absolute target; the gripper / grab entry stays absolute. Same loss, same
            normalised action: only what the network's output means changes, so "hold still" is an
            output of 0 instead of the robot's pose copied through the GRU. False (default) is the
            released parameterisation. Why: in Block3D-Platforms the cpu-preset PLATO, fed its own
            training play, commands the waypoint a median 26 mm sideways of the held grasp pose while
            the fingers close (46 mm from a fresh state after a re-plan; Play-LMP 13 / 20 mm), the
            same on held-out play (docs/results/block3d_platforms_cpu_grasp_fit.json). Measured against
            it: PLATO on that play, seed 0, fell from 53.8 to 5.0 % (training L1 0.028, the table's runs 0.040):
            the arm hovers near where it starts and never reaches the box, since an offset near 0 (the
            play's many held waypoints) fits most frames, and nothing anchors the waypoint to the
            object (docs/results/block3d_platforms_cpu_residual_pose.md). Kept off.
        action_head: what the policy network's output is. ``l1`` (default, as released): the waypoint,
            trained with L1. ``mixture``: ``action_components`` candidate waypoints and their weights
            (a mixture of Laplace densities of scale ``action_mixture_scale``, in units of each action
            entry's std), trained by likelihood; the action is the most likely candidate's waypoint
            (:class:`.networks.WaypointMixture`). Why: where the play holds two next moves for one
            state, the L1 head settles between them (Block2D's Tip: every method glides into the block
            where the demonstrator stops, then strikes; docs/notes.md, "Block2D Tip, measured"). In
            Block2D it lifts PLATO's Tip from 35 to 65 % over three seeds and neither baseline's average
            (docs/results/block2d_cpu_mixture.md), so every config keeps ``l1``.
        action_components: K of the ``mixture`` head.
        action_mixture_scale: the ``mixture`` head's scale b: with K = 1 its loss is the L1 head's;
            candidates closer than about b act as one. 0.05 is below the L1 head's training error on
            Block2D (0.07) and a tenth of the gap between a stop beside the block and a strike.
        optimizer_*: Adam as in the released trainer (docs/reference.md, 'Optimisation'): lr 2e-4/512
            per sample, i.e. 4e-4 at batch 1024. They are policy fields because lerobot-train ignores
            ``--optimizer.*`` while ``use_policy_training_preset`` is true (the default); scale the lr with
            ``--batch_size`` yourself.
    """

    horizon: int = 20
    replan_horizon: int = 20
    flush_horizon: int | None = None
    policy_hidden_size: int = 64
    policy_head_size: int = 64
    policy_head_layers: int = 1
    window_sampling: str = "released_code"
    goal_names: list[str] | None = None  # names of the goal entries, copied from the training dataset
    robot_names: list[str] | None = None
    object_names: list[str] | None = None
    masked_policy_inputs: list[str] = field(default_factory=list)
    masked_input_dropout: float = 0.0
    changepoint_weight: float = 30.0
    mid_contact_goal: str = "as_drawn"
    goal_statistics: str = "object_state"
    windows_per_frame: int = 1
    state_noise_std: float = 0.0
    state_noise_keys: list[str] = field(default_factory=lambda: list(DEFAULT_NOISE_KEYS))
    input_clip: float = 0.0
    residual_pose: bool = False
    action_head: str = "l1"
    action_components: int = 4
    action_mixture_scale: float = 0.05

    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "STATE": NormalizationMode.MEAN_STD,
            "ENV": NormalizationMode.MEAN_STD,
            "ACTION": NormalizationMode.MEAN_STD,
        }
    )

    optimizer_lr: float = 4e-4
    optimizer_betas: tuple[float, float] = (0.9, 0.999)
    optimizer_eps: float = 1e-8
    optimizer_weight_decay: float = 5e-6
    optimizer_grad_clip_norm: float = 0.0  # the released trainer does not clip

    def __post_init__(self):
        super().__post_init__()
        if self.horizon < 2:
            raise ValueError(f"horizon must be >= 2 (the policy learns from H - 1 steps), got {self.horizon}.")
        if self.replan_horizon < 1:
            raise ValueError(f"replan_horizon must be >= 1, got {self.replan_horizon}.")
        if self.flush_horizon is not None and self.flush_horizon < 1:
            raise ValueError(f"flush_horizon must be >= 1 (None: replan_horizon), got {self.flush_horizon}.")
        if self.windows_per_frame < 1:
            raise ValueError(f"windows_per_frame must be >= 1, got {self.windows_per_frame}.")
        if self.changepoint_weight <= 0.0:
            raise ValueError(f"changepoint_weight must be > 0, got {self.changepoint_weight}.")
        if not 0.0 <= self.masked_input_dropout < 1.0:
            raise ValueError(f"masked_input_dropout must be in [0, 1), got {self.masked_input_dropout}.")
        if self.goal_statistics not in GOAL_STATISTICS:
            raise ValueError(f"goal_statistics must be one of {GOAL_STATISTICS}, got {self.goal_statistics!r}.")
        if self.mid_contact_goal not in MID_CONTACT_GOALS:
            raise ValueError(f"mid_contact_goal must be one of {MID_CONTACT_GOALS}, got {self.mid_contact_goal!r}.")
        if self.window_sampling not in WINDOW_SAMPLING_MODES:
            raise ValueError(f"window_sampling must be one of {WINDOW_SAMPLING_MODES}, got {self.window_sampling!r}.")
        check_noise_options(self.state_noise_std, self.state_noise_keys)
        if self.input_clip < 0.0:
            raise ValueError(f"input_clip must be >= 0 (0 disables it), got {self.input_clip}.")
        self.check_action_head()

    def check_action_head(self) -> None:
        if self.action_head not in ACTION_HEADS:
            raise ValueError(f"action_head must be one of {ACTION_HEADS}, got {self.action_head!r}.")
        if self.action_head == "mixture":
            if self.action_components < 1 or self.action_mixture_scale <= 0.0:
                raise ValueError(
                    f"the mixture head needs action_components >= 1 and action_mixture_scale > 0, got "
                    f"{self.action_components} and {self.action_mixture_scale}."
                )
            if self.residual_pose:
                raise ValueError(
                    "residual_pose offsets one waypoint from the robot's pose; with action_head=mixture there are "
                    "several: train with one of the two."
                )

    def get_optimizer_preset(self) -> AdamConfig:
        return AdamConfig(
            lr=self.optimizer_lr,
            betas=self.optimizer_betas,
            eps=self.optimizer_eps,
            weight_decay=self.optimizer_weight_decay,
            grad_clip_norm=self.optimizer_grad_clip_norm,
        )

    def get_scheduler_preset(self) -> None:
        return None

    def validate_features(self) -> None:
        """Keep only the three inputs the networks read, and check their shapes agree.

        ``make_policy`` fills ``input_features`` with every non-action dataset feature; the
        policy reads robot state, object state and goal only, and the goal must have the object
        state's layout (goals are object features only; docs/reference.md, 'Features').
        """
        missing = [key for key in REQUIRED_INPUTS if key not in self.input_features]
        if missing:
            raise ValueError(
                f"{type(self).__name__} needs the input features {list(REQUIRED_INPUTS)}; missing {missing}. "
                f"Train on a segmented play dataset (plato-segment adds '{OBS_GOAL}')."
            )
        if ACTION not in self.output_features:
            raise ValueError(f"{type(self).__name__} needs the output feature '{ACTION}'.")
        self.input_features = {key: self.input_features[key] for key in REQUIRED_INPUTS}
        self.output_features = {ACTION: self.output_features[ACTION]}
        for key in REQUIRED_INPUTS + (ACTION,):
            feature = self.input_features.get(key) or self.output_features[key]
            if len(feature.shape) != 1:
                raise ValueError(f"'{key}' must be a vector, got shape {tuple(feature.shape)}.")
        if self.goal_dim != self.object_dim:
            raise ValueError(
                f"feature shapes mismatch: '{OBS_GOAL}' has shape ({self.goal_dim},) but "
                f"'{OBS_ENV_STATE}' has ({self.object_dim},); the goal must be an object state."
            )

    def policy_input_masks(self) -> tuple[list[bool], list[bool]]:
        """Per entry of (robot state, object state): True where ``masked_policy_inputs`` hides it."""
        masks = input_masks(
            self.masked_policy_inputs,
            {OBS_STATE: self.robot_names or [], OBS_ENV_STATE: self.object_names or []},
            {OBS_STATE: self.robot_dim, OBS_ENV_STATE: self.object_dim},
        )
        return masks[OBS_STATE], masks[OBS_ENV_STATE]

    @property
    def gru_reset_every(self) -> int:
        """Test-time steps between policy GRU resets: ``flush_horizon``, or at every re-plan as released."""
        return self.flush_horizon or self.replan_horizon

    @property
    def robot_dim(self) -> int:
        return self.input_features[OBS_STATE].shape[0]

    @property
    def object_dim(self) -> int:
        return self.input_features[OBS_ENV_STATE].shape[0]

    @property
    def goal_dim(self) -> int:
        return self.input_features[OBS_GOAL].shape[0]

    @property
    def action_dim(self) -> int:
        return self.output_features[ACTION].shape[0]

    @property
    def observation_delta_indices(self) -> None:
        """Single frames: the policy's in-memory sampler draws the windows.

        Why: docs/training.md, 'Why the policy draws its own windows'.
        """
        return None

    @property
    def action_delta_indices(self) -> None:
        return None

    @property
    def reward_delta_indices(self) -> None:
        return None


@dataclass
class LatentPlanConfig(PlayConfig):
    """Fields of the latent-plan methods (PLATO and Play-LMP).

    Attributes:
        latent_dim: |z| (Block2D 16, 3D 64).
        beta: weight of KL(posterior || prior) (Block2D 1e-3; most 3D PLATO runs 1e-4).
        posterior_hidden_size: hidden size of the 2-layer bidirectional GRU posterior E (the
            released code ties it to the policy size unless ``--posterior_hidden_size``).
        prior_width: width W of the prior MLP E' (3 hidden layers).
    """

    latent_dim: int = 16
    beta: float = 1e-3
    posterior_hidden_size: int = 128
    prior_width: int = 128
