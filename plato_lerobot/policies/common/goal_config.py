"""Config mixin of ``gc_act`` / ``gc_diffusion`` (light: imported when the plugin registers the types).

The goal handling itself is described in :mod:`plato_lerobot.policies.common.goal_conditioning`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import FeatureType, PolicyFeature

from plato_lerobot.features import ACTION, OBS_ENV_STATE, OBS_GOAL, OBS_STATE
from plato_lerobot.policies.common.config import GOAL_STATISTICS, MID_CONTACT_GOALS, input_masks
from plato_lerobot.policies.common.noise import DEFAULT_NOISE_KEYS, check_noise_options

GOAL_SOURCES = ("hindsight", "dataset")
GC_INPUTS = (OBS_STATE, OBS_ENV_STATE, OBS_GOAL)


@dataclass
class GoalConditioning:
    """Config fields and feature handling shared by ``gc_act`` and ``gc_diffusion`` (mixed in first).

    Attributes:
        goal_source: the training goal, ``hindsight`` (default: Play-GCBC's rule, a future object
            state of the same episode) or ``dataset`` (the segmented dataset's ``observation.goal``
            column). Evaluation always uses the world's goal. See the module docstring.
        goal_statistics: ``object_state`` (default) normalises the goal with the object state's
            statistics, ``goal`` with ``observation.goal``'s; as the play policies' field of the same
            name (docs/training.md, "Goal statistics").
        hindsight_horizon: H of the hindsight rule: the goal is k steps ahead, k uniform in [1, H - 1],
            clipped to the episode's last frame. 20 = Play-GCBC's Block2D window (the 3D configs: 40).
            Block2D's goal demos take 30-100 steps; at PLATO's 384k samples, 2 seeds, H 40 takes ACT
            from 30.4 to 53.2 % and Diffusion Policy from 32.5 to 37.5 %
            (docs/results/block2d_cpu_lerobot_horizon.md). configs/block2d keep 20 until a third seed,
            the ``stage_end`` goal rule and the play methods' own H = 40 are measured.
        mid_contact_goal: where a hindsight goal inside a contact run goes, as the play methods'
            field of the same name (``as_drawn``, the default, ``contact_end`` or ``stage_end``;
            docs/notes.md, "Goals caught mid-contact").
        state_noise_std: std of Gaussian noise added to the normalised ``state_noise_keys`` of each
            training batch (:mod:`plato_lerobot.policies.common.noise`); 0 disables it.
        state_noise_keys: which inputs get the noise: any of ``observation.state``,
            ``observation.environment_state`` (the object part only) and ``observation.goal`` (the
            appended goal part).
        chunks_from_memory: build each training sample (the action chunk, Diffusion's observation
            frames) from the dataset's columns read once into memory, instead of LeRobot's per-item
            queries: the same frames, pads and normalisation, 4-14 ms less per frame on one CPU core
            (:mod:`plato_lerobot.policies.common.chunks`). False: LeRobot's loader, as plain ACT.
        windows_per_frame: training samples per frame LeRobot's loader delivers (needs
            ``chunks_from_memory``): the network sees ``batch_size x windows_per_frame`` samples, the
            extra ones drawn uniformly from the play, as the play methods' field of the same name.
        changepoint_weight: 1 (default): LeRobot's frames, uniform over the play. w > 1: the frames
            whose action differs from the previous frame's are drawn w times as often as the others
            (needs ``chunks_from_memory``), the chunk losses' form of the play methods' loss weight of
            the same name (30 there; :mod:`plato_lerobot.policies.common.chunks`). Ablated in Block2D
            at PLATO's 384k samples, 2 seeds: w = 30 takes ACT from 30.4 to 24.6 % and leaves Diffusion
            Policy at 32.5 / 31.1 %, so 1 stays (docs/results/block2d_cpu_lerobot_changepoint.md).
        masked_policy_inputs: entries of the robot or object state the network does not see, as
            ``"<key>.<name>"`` (e.g. ``"observation.state.vx"``), as the play policies' field of the same
            name: set to 0 after normalisation (the dataset mean), in training and in the saved
            preprocessor alike. Block2D's ego is kinematic, so its velocity is the previous command
            (docs/notes.md, "The copycat problem"); masking ``vx`` / ``vy`` changes neither baseline at
            PLATO's 384k samples (2 seeds: ACT 30.4 -> 29.6 %, Diffusion 32.5 -> 35.4 %;
            docs/results/block2d_cpu_lerobot_velocity.md), so the configs show it.
        robot_names, object_names: names of the ``observation.state`` / ``observation.environment_state``
            entries, copied from the training dataset (they resolve ``masked_policy_inputs``).
    """

    goal_source: str = "hindsight"
    goal_statistics: str = "object_state"
    hindsight_horizon: int = 20
    mid_contact_goal: str = "as_drawn"
    state_noise_std: float = 0.0
    state_noise_keys: list[str] = field(default_factory=lambda: list(DEFAULT_NOISE_KEYS))
    chunks_from_memory: bool = True
    windows_per_frame: int = 1
    changepoint_weight: float = 1.0
    masked_policy_inputs: list[str] = field(default_factory=list)
    robot_names: list[str] | None = None
    object_names: list[str] | None = None

    def __post_init__(self):
        super().__post_init__()
        if self.goal_source not in GOAL_SOURCES:
            raise ValueError(f"goal_source must be one of {GOAL_SOURCES}, got {self.goal_source!r}.")
        if self.goal_statistics not in GOAL_STATISTICS:
            raise ValueError(f"goal_statistics must be one of {GOAL_STATISTICS}, got {self.goal_statistics!r}.")
        if self.mid_contact_goal not in MID_CONTACT_GOALS:
            raise ValueError(f"mid_contact_goal must be one of {MID_CONTACT_GOALS}, got {self.mid_contact_goal!r}.")
        if self.hindsight_horizon < 2:
            raise ValueError(
                f"hindsight_horizon must be >= 2 (a goal at least 1 step ahead), got {self.hindsight_horizon}."
            )
        check_noise_options(self.state_noise_std, self.state_noise_keys)
        if self.windows_per_frame < 1:
            raise ValueError(f"windows_per_frame must be >= 1, got {self.windows_per_frame}.")
        if self.changepoint_weight <= 0.0:
            raise ValueError(f"changepoint_weight must be > 0, got {self.changepoint_weight}.")
        for name, value, plain in (
            ("windows_per_frame", self.windows_per_frame, 1),
            ("changepoint_weight", self.changepoint_weight, 1.0),
        ):
            if value != plain and not self.chunks_from_memory:
                raise ValueError(
                    f"{name}={value} draws its training frames from memory: set --policy.chunks_from_memory=true, "
                    f"or {name}={plain} for LeRobot's loader."
                )

    def masked_entries(self) -> dict[str, list[int]]:
        """Per input key, the indices ``masked_policy_inputs`` hides (keys without any left out)."""
        masks = input_masks(
            self.masked_policy_inputs,
            {OBS_STATE: self.robot_names or [], OBS_ENV_STATE: self.object_names or []},
            {OBS_STATE: len(self.robot_names or []), OBS_ENV_STATE: len(self.object_names or [])},
        )
        return {key: [i for i, hidden in enumerate(mask) if hidden] for key, mask in masks.items() if any(mask)}

    # LeRobot's loader reads these to fetch chunks; from memory it fetches single frames and
    # MemoryChunks applies the model's own deltas (chunk_*_deltas).
    @property
    def observation_delta_indices(self) -> list[int] | None:
        return None if self.chunks_from_memory else self.chunk_observation_deltas

    @property
    def action_delta_indices(self) -> list[int] | None:
        return None if self.chunks_from_memory else self.chunk_action_deltas

    @property
    def chunk_observation_deltas(self) -> list[int] | None:
        """The observation frames the model reads, relative to the current one (ACT: None, the current frame)."""
        return super().observation_delta_indices

    @property
    def chunk_action_deltas(self) -> list[int]:
        """The actions the model is trained to predict, relative to the current frame."""
        return super().action_delta_indices

    @property
    def env_state_feature(self) -> PolicyFeature | None:
        """What the network reads as object state: ``[environment_state, goal]`` (width o + g)."""
        if not self.input_features or OBS_ENV_STATE not in self.input_features:
            return None
        objects, goal = self.input_features[OBS_ENV_STATE], self.input_features.get(OBS_GOAL)
        width = objects.shape[0] + (goal.shape[0] if goal is not None else 0)
        return PolicyFeature(FeatureType.ENV, (width,))

    @property
    def object_dim(self) -> int:
        return self.input_features[OBS_ENV_STATE].shape[0]

    def validate_features(self) -> None:
        """Keep robot state, object state and goal (the segmented dataset's), then LeRobot's own checks."""
        missing = [key for key in GC_INPUTS if key not in self.input_features]
        if missing:
            raise ValueError(
                f"{type(self).__name__} needs the input features {list(GC_INPUTS)}; missing {missing}. Train on a "
                f"segmented play dataset (plato-segment adds '{OBS_GOAL}'); for ACT / Diffusion without a goal use "
                "--policy.type=act / diffusion (docs/training.md)."
            )
        if ACTION not in self.output_features:
            raise ValueError(f"{type(self).__name__} needs the output feature '{ACTION}'.")
        self.input_features = {key: self.input_features[key] for key in GC_INPUTS}
        self.output_features = {ACTION: self.output_features[ACTION]}
        goal, objects = self.input_features[OBS_GOAL].shape, self.input_features[OBS_ENV_STATE].shape
        if goal != objects:
            raise ValueError(
                f"feature shapes mismatch: '{OBS_GOAL}' has shape {tuple(goal)} but '{OBS_ENV_STATE}' has "
                f"{tuple(objects)}; the goal must be an object state."
            )
        super().validate_features()
