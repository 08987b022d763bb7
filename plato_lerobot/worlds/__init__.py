"""The worlds. Importing this registers their gymnasium ids (cheap: no physics is imported).

Every world is one entry of ``plato_lerobot.worlds.registry.WORLDS`` (docs/adding_a_world.md).
"""

import gymnasium as gym

from plato_lerobot.worlds import registry
from plato_lerobot.worlds.registry import WORLDS, WorldSpec


def register_gym_id(spec: WorldSpec) -> None:
    """Make ``gym.make(spec.gym_id)`` build the world (its env class, imported on first make)."""
    if spec.gym_id not in gym.registry:
        gym.register(id=spec.gym_id, entry_point=spec.entry_point)


for _spec in WORLDS.values():
    register_gym_id(_spec)


def add_world(spec: WorldSpec) -> WorldSpec:
    """Register a world at run time, as the package registers its own: registry entry and gym id.

    Its LeRobot env config (``--env.type=plato_<name>``) is made from the entry when first asked for
    (``lerobot_envs.env_config_class``). For a world outside the package, ``spec.package`` names its folder.
    """
    registry.register(spec)
    register_gym_id(spec)
    return spec
