"""Block3D-Platforms' scripted primitives: the Panda block pushes (4 directions) and lifts onto a platform."""

from plato_lerobot.worlds.panda.block_primitives import (
    LIFT,
    PUSH,
    Scene as TabletopScene,
    feasible_choices,
    make_primitive,
)


class Scene(TabletopScene):
    """The block scene with the four platforms around the table (what makes a lift feasible)."""

    PLATFORMS = True


KINDS = (PUSH, LIFT)

__all__ = ["KINDS", "Scene", "feasible_choices", "make_primitive"]
