"""The worlds as LeRobot env types (``--env.type=plato_block2d``, ``plato_block3d_flat``, ``plato_block3d_platforms``,
``plato_mug3d_platforms``, ``plato_playroom3d``), for lerobot-eval and lerobot-train.

LeRobot builds an env from its config with ``gym.make(config.gym_id, **config.gym_kwargs)``
and maps the observation keys with ``features_map``: ``agent_pos`` -> ``observation.state``,
``environment_state`` -> ``observation.environment_state`` and ``goal`` -> ``observation.goal``
(LeRobot passes extra array keys through as ``observation.<key>``).

``--env.task`` takes one task, a comma-separated list, or ``all``: several tasks become one
LeRobot task group each (``{task: {0: VectorEnv}}``), so a single ``lerobot-eval`` call reports
success per task in ``eval_info.json`` (``per_group``).

``--env.object_noise_std=S`` adds Gaussian noise of std S (the world's length unit: pixels in
Block2D, metres in 3D) to the object's observed position, and ``--env.object_angle_noise_std=A``
noise of std A (radians) to its observed orientation: what an object tracker gets wrong.
Velocities, sizes and joint states stay exact. The noise is drawn from the env's ``np_random`` at
every reset and step; the world itself, its goal and its success check see the true state
(:class:`ObjectStateNoise`).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig

from plato_lerobot import features as F
from plato_lerobot.envs.registry import WORLDS


def _features(world: str) -> dict[str, PolicyFeature]:
    """The policy features of ``world``, their widths counted from its registry entry's feature names."""
    spec = WORLDS[world]
    return {
        F.ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(spec.action_dim,)),
        F.ENV_AGENT_POS: PolicyFeature(type=FeatureType.STATE, shape=(spec.agent_dim,)),
        F.ENV_ENVIRONMENT_STATE: PolicyFeature(type=FeatureType.ENV, shape=(spec.object_dim,)),
        F.ENV_GOAL: PolicyFeature(type=FeatureType.STATE, shape=(spec.object_dim,)),
    }


def _features_map() -> dict[str, str]:
    return {F.ACTION: F.ACTION, **F.ENV_TO_DATASET_KEY}


POSITION_NAMES = ("x", "y", "z")  # object-state entries a tracker's position error lands on
ANGLE_NAMES = ("angle", "roll", "pitch", "yaw")  # ... and its orientation error


def object_noise_scale(world: str, position_std: float, angle_std: float = 0.0) -> np.ndarray:
    """Per-entry noise std of ``world``'s observed object state: its position and orientation entries only."""
    if position_std < 0 or angle_std < 0:
        raise ValueError(f"object noise stds must be >= 0, got position {position_std}, angle {angle_std}.")
    names = WORLDS[world].environment_state_names
    return np.array([position_std if n in POSITION_NAMES else angle_std if n in ANGLE_NAMES else 0.0 for n in names])


class ObjectStateNoise(gym.ObservationWrapper):
    """Observation noise on the object state: ``environment_state + scale * N(0, 1)`` from the env's ``np_random``.

    ``scale`` is one std per object-state entry (:func:`object_noise_scale`). Only the observation
    is perturbed (robot state and goal are not).
    """

    def __init__(self, env: gym.Env, scale: np.ndarray):
        super().__init__(env)
        self.scale = np.asarray(scale, np.float64)
        if np.any(self.scale < 0):
            raise ValueError(f"object noise stds must be >= 0, got {self.scale.tolist()}.")

    def observation(self, observation: dict) -> dict:
        observation = dict(observation)
        objects = np.asarray(observation[F.ENV_ENVIRONMENT_STATE])
        noise = self.scale * self.np_random.standard_normal(size=objects.shape)
        observation[F.ENV_ENVIRONMENT_STATE] = (objects + noise).astype(objects.dtype)
        return observation


@dataclass
class PlatoEnvConfig(EnvConfig):
    """What every PLATO world shares: task selection, several tasks per call, the gym kwargs.

    ``object_noise_std``: std of Gaussian noise on the object's observed position, in the world's
    length unit (pixels, metres); ``object_angle_noise_std``: on its observed orientation, in
    radians (0: none; :class:`ObjectStateNoise`).
    """

    episode_length: int = 200  # upper bound only: a task episode ends at its goal demo's length + 50
    render_size: int = 200
    object_noise_std: float = 0.0
    object_angle_noise_std: float = 0.0

    world = ""  # registry name (a class attribute, not a config field)

    @property
    def world_module(self) -> str:
        """Module that defines the world's ``TASKS`` (imported lazily: plugin import stays light)."""
        return WORLDS[self.world].benchmark_tasks

    @property
    def gym_id(self) -> str:
        return WORLDS[self.world].gym_id

    @property
    def package_name(self) -> str:
        return "plato_lerobot"

    def task_names(self) -> list[str]:
        """``task`` resolved: one name, a comma-separated list, or ``all`` of the world's tasks."""
        known = list(importlib.import_module(self.world_module).TASKS)
        if self.task in (None, "", "all"):
            return known
        names = [name.strip() for name in self.task.split(",")]
        unknown = [name for name in names if name not in known]
        if unknown:
            raise ValueError(f"Unknown task(s) {unknown} for --env.type={self.type}; choose from {known} or 'all'.")
        return names

    def world_kwargs(self) -> dict:
        """Extra constructor arguments of the world."""
        return {}

    def gym_kwargs_for(self, task: str) -> dict:
        return {
            "task": task,
            "render_mode": "rgb_array",
            "render_size": self.render_size,
            "max_episode_steps": self.episode_length,
            **self.world_kwargs(),
        }

    @property
    def gym_kwargs(self) -> dict:
        return self.gym_kwargs_for(self.task_names()[0])

    def make_task_env(self, task: str) -> gym.Env:
        """One env of ``task`` as lerobot-eval runs it, with the object-state noise when asked for."""
        env = gym.make(self.gym_id, disable_env_checker=True, **self.gym_kwargs_for(task))
        scale = object_noise_scale(self.world, self.object_noise_std, self.object_angle_noise_std)
        return ObjectStateNoise(env, scale) if scale.any() else env

    def create_envs(self, n_envs: int, use_async_envs: bool = False) -> dict[str, dict[int, gym.vector.VectorEnv]]:
        vector_env = gym.vector.AsyncVectorEnv if (use_async_envs and n_envs > 1) else gym.vector.SyncVectorEnv
        extra = {"context": "forkserver"} if vector_env is gym.vector.AsyncVectorEnv else {}
        envs = {}
        if self.object_noise_std < 0 or self.object_angle_noise_std < 0:
            raise ValueError(f"--env.object_noise_std and --env.object_angle_noise_std must be >= 0, got "
                             f"{self.object_noise_std} and {self.object_angle_noise_std}.")
        for task in self.task_names():
            make = lambda task=task: self.make_task_env(task)  # noqa: E731
            envs[task] = {0: vector_env([make] * n_envs, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP, **extra)}
        return envs


@EnvConfig.register_subclass(WORLDS["block2d"].env_type)
@dataclass
class Block2DEnvConfig(PlatoEnvConfig):
    """Block2D (``plato/Block2D-v0``). ``task``: one of ``block2d.TASKS``, a comma-separated list, or ``all``."""

    world = "block2d"
    task: str | None = WORLDS["block2d"].default_task
    fps: int = F.FPS
    fixed_mass: bool = False
    features: dict[str, PolicyFeature] = field(default_factory=lambda: _features("block2d"))
    features_map: dict[str, str] = field(default_factory=_features_map)

    def world_kwargs(self) -> dict:
        return {"fixed_mass": self.fixed_mass}


@dataclass
class Block3DEnvConfig(PlatoEnvConfig):
    """What the Panda worlds share (15-D robot state, 7-D waypoint action; a 15-D object state unless the world says otherwise)."""

    fps: int = F.FPS
    fixed_mass: bool = False
    features: dict[str, PolicyFeature] = field(default_factory=lambda: _features("block3d_flat"))
    features_map: dict[str, str] = field(default_factory=_features_map)

    def world_kwargs(self) -> dict:
        return {"fixed_mass": self.fixed_mass}


@EnvConfig.register_subclass(WORLDS["block3d_flat"].env_type)
@dataclass
class Block3DFlatEnvConfig(Block3DEnvConfig):
    """Block3D-Flat (``plato/Block3D-Flat-v0``). ``task``: one of ``block3d_flat.TASKS``, a comma-separated list, or ``all``."""

    world = "block3d_flat"
    task: str | None = WORLDS["block3d_flat"].default_task


@EnvConfig.register_subclass(WORLDS["block3d_platforms"].env_type)
@dataclass
class Block3DPlatformsEnvConfig(Block3DEnvConfig):
    """Block3D-Platforms (``plato/Block3D-Platforms-v0``). ``task``: one of ``block3d_platforms.TASKS``, a list, or ``all``."""

    world = "block3d_platforms"
    task: str | None = WORLDS["block3d_platforms"].default_task


@EnvConfig.register_subclass(WORLDS["mug3d_platforms"].env_type)
@dataclass
class Mug3DPlatformsEnvConfig(Block3DEnvConfig):
    """Mug3D-Platforms (``plato/Mug3D-Platforms-v0``). ``task``: one of ``mug3d_platforms.TASKS``, a list, or ``all``.

    ``yaw_range``: ``full`` (initial mug yaw in [-pi, pi), the paper's main table and (S+)) or
    ``subset`` ([-pi/4, pi/4], the paper's (S) cut).
    """

    world = "mug3d_platforms"
    task: str | None = WORLDS["mug3d_platforms"].default_task
    yaw_range: str = "full"
    features: dict[str, PolicyFeature] = field(default_factory=lambda: _features("mug3d_platforms"))

    def world_kwargs(self) -> dict:
        return {**super().world_kwargs(), "yaw_range": self.yaw_range}


@EnvConfig.register_subclass(WORLDS["playroom3d"].env_type)
@dataclass
class Playroom3DEnvConfig(Block3DEnvConfig):
    """Playroom3D (``plato/Playroom3D-v0``). ``task``: one of ``playroom3d.TASKS``, a comma-separated list, or ``all``.

    The object state is the block's 15 entries and the drawer's and cabinet door's joint position and velocity.
    """

    world = "playroom3d"
    task: str | None = WORLDS["playroom3d"].default_task
    features: dict[str, PolicyFeature] = field(default_factory=lambda: _features("playroom3d"))


def env_config_class(world: str) -> type[PlatoEnvConfig]:
    """The LeRobot env config class of ``world`` (its registry entry's ``env_config``)."""
    return globals()[WORLDS[world].env_config]


for _name, _spec in WORLDS.items():  # every registered world has its env type here
    assert env_config_class(_name).world == _name and EnvConfig.get_choice_class(_spec.env_type) is env_config_class(_name), _name
