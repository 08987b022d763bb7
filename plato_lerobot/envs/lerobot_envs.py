"""The worlds as LeRobot env types (``--env.type=plato_block2d``), for lerobot-eval and lerobot-train.

LeRobot builds an env from its config with ``gym.make(config.gym_id, **config.gym_kwargs)``
and maps the observation keys with ``features_map``: ``agent_pos`` -> ``observation.state``,
``environment_state`` -> ``observation.environment_state`` and ``goal`` -> ``observation.goal``
(LeRobot passes extra array keys through as ``observation.<key>``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig

from plato_lerobot import features as F


def _features(agent_dim: int, object_dim: int, action_dim: int) -> dict[str, PolicyFeature]:
    return {
        F.ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(action_dim,)),
        F.ENV_AGENT_POS: PolicyFeature(type=FeatureType.STATE, shape=(agent_dim,)),
        F.ENV_ENVIRONMENT_STATE: PolicyFeature(type=FeatureType.ENV, shape=(object_dim,)),
        F.ENV_GOAL: PolicyFeature(type=FeatureType.STATE, shape=(object_dim,)),
    }


def _features_map() -> dict[str, str]:
    return {F.ACTION: F.ACTION, **F.ENV_TO_DATASET_KEY}


@EnvConfig.register_subclass("plato_block2d")
@dataclass
class Block2DEnvConfig(EnvConfig):
    """Block2D (``plato/Block2D-v0``). ``task`` is one of the world's tasks (see ``block2d.TASKS``)."""

    task: str | None = "push_left"
    fps: int = F.FPS
    # Upper bound only: a task episode is truncated by the world after its goal demo + 50 steps.
    episode_length: int = 200
    fixed_mass: bool = False
    render_size: int = 200
    features: dict[str, PolicyFeature] = field(default_factory=lambda: _features(5, 8, 3))
    features_map: dict[str, str] = field(default_factory=_features_map)

    @property
    def package_name(self) -> str:
        return "plato_lerobot"

    @property
    def gym_id(self) -> str:
        return "plato/Block2D-v0"

    @property
    def gym_kwargs(self) -> dict:
        return {
            "task": self.task,
            "fixed_mass": self.fixed_mass,
            "render_mode": "rgb_array",
            "render_size": self.render_size,
            "max_episode_steps": self.episode_length,
        }
