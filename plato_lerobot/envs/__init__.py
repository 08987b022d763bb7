"""The worlds. Importing this registers their gymnasium ids (cheap: no physics is imported).

Every world is one entry of ``plato_lerobot.envs.registry.WORLDS`` (docs/adding_a_world.md).
"""

import gymnasium as gym

from plato_lerobot.envs.base import play_observation_space  # noqa: F401  (kept importable from here)
from plato_lerobot.envs.registry import WORLDS as WORLD_SPECS

# world name (as used by the CLIs and LeRobot env types ``plato_<name>``) -> gymnasium id
WORLDS = {name: spec.gym_id for name, spec in WORLD_SPECS.items()}

for _spec in WORLD_SPECS.values():
    if _spec.gym_id not in gym.registry:
        gym.register(id=_spec.gym_id, entry_point=_spec.entry_point)
