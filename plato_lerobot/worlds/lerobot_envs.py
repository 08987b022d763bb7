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
import re
from dataclasses import dataclass, field, make_dataclass
from functools import partial

import gymnasium as gym
import numpy as np
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig

from plato_lerobot import features as F
from plato_lerobot.worlds import registry
from plato_lerobot.worlds.registry import WORLDS, WorldSpec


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

    fps: int = F.FPS
    episode_length: int = 200  # upper bound only: a task episode ends at its goal demo's length + 50
    render_size: int = 200
    object_noise_std: float = 0.0
    object_angle_noise_std: float = 0.0

    features_map: dict[str, str] = field(default_factory=_features_map)

    world = ""  # registry name (a class attribute, not a config field)

    @property
    def world_module(self) -> str:
        """Module that defines the world's ``TASKS`` (imported lazily: plugin import stays light)."""
        return WORLDS[self.world].module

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
        """The world's constructor arguments that this config exposes (its registry entry's ``env_options``)."""
        return {option.name: getattr(self, option.name) for option in WORLDS[self.world].env_options}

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
            raise ValueError(
                f"--env.object_noise_std and --env.object_angle_noise_std must be >= 0, got "
                f"{self.object_noise_std} and {self.object_angle_noise_std}."
            )
        for task in self.task_names():
            make = lambda task=task: self.make_task_env(task)  # noqa: E731
            envs[task] = {0: vector_env([make] * n_envs, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP, **extra)}
        return envs


def _config_class_name(spec: WorldSpec) -> str:
    return re.sub(r"\W", "", spec.title) + "EnvConfig"  # Block3D-Flat: Block3DFlatEnvConfig


def make_env_config_class(spec: WorldSpec) -> type[PlatoEnvConfig]:
    """The LeRobot env config of a world, derived from its registry entry, registered as ``plato_<name>``.

    Its fields: PlatoEnvConfig's, ``task`` (default: the world's), the world's feature widths and its
    ``env_options`` (constructor arguments, passed through :meth:`PlatoEnvConfig.world_kwargs`).
    """
    fields = [
        ("task", str | None, field(default=spec.default_task)),
        ("features", dict[str, PolicyFeature], field(default_factory=partial(_features, spec.name))),
        *((option.name, type(option.default), field(default=option.default)) for option in spec.env_options),
    ]
    options = "".join(
        f"\n    ``{option.name}`` (default ``{option.default!r}``): {option.doc}." for option in spec.env_options
    )
    doc = (
        f"{spec.title} (``{spec.gym_id}``). ``task``: one of its tasks, a comma-separated list, or ``all``.\n{options}"
    )
    config_class = make_dataclass(
        _config_class_name(spec),
        fields,
        bases=(PlatoEnvConfig,),
        module=__name__,
        namespace={"world": spec.name, "__doc__": doc},
    )
    globals()[config_class.__name__] = config_class  # importable by name: pickled by reference into vector-env workers
    return EnvConfig.register_subclass(spec.env_type)(config_class)


ENV_CONFIGS: dict[str, type[PlatoEnvConfig]] = {name: make_env_config_class(spec) for name, spec in WORLDS.items()}


def env_config_class(world: str) -> type[PlatoEnvConfig]:
    """The LeRobot env config class of ``world``, made from its registry entry when first asked for."""
    if world not in ENV_CONFIGS:
        ENV_CONFIGS[world] = make_env_config_class(registry.world(world))
    return ENV_CONFIGS[world]
