"""The worlds. Importing this registers their gymnasium ids (cheap: no physics is imported)."""

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from plato_lerobot import features as F

# world name (as used by the CLIs and LeRobot env types ``plato_<name>``) -> (gymnasium id, entry point)
_ENTRY_POINTS = {
    "block2d": ("plato/Block2D-v0", "plato_lerobot.envs.block2d:Block2DEnv"),
    "block3d_flat": ("plato/Block3D-Flat-v0", "plato_lerobot.envs.block3d_flat:Block3DFlatEnv"),
    "block3d_platforms": ("plato/Block3D-Platforms-v0", "plato_lerobot.envs.block3d_platforms:Block3DPlatformsEnv"),
}
WORLDS = {world: gym_id for world, (gym_id, _) in _ENTRY_POINTS.items()}

for _gym_id, _entry_point in _ENTRY_POINTS.values():
    if _gym_id not in gym.registry:
        gym.register(id=_gym_id, entry_point=_entry_point)


def play_observation_space(agent_dim: int, object_dim: int) -> spaces.Dict:
    """The observation every world returns: robot state, object state and a goal object state."""
    limit = np.float32(np.finfo(np.float32).max)
    box = lambda n: spaces.Box(-limit, limit, shape=(n,), dtype=np.float32)  # noqa: E731
    return spaces.Dict({F.ENV_AGENT_POS: box(agent_dim), F.ENV_ENVIRONMENT_STATE: box(object_dim), F.ENV_GOAL: box(object_dim)})
