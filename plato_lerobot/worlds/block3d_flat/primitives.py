"""Block3D-Flat's scripted primitives: the Panda block pushes (4 directions) and top rotations (+/-)."""

from plato_lerobot.worlds.panda.block_primitives import PUSH, TOP_ROTATE, Scene, feasible_choices, make_primitive

KINDS = (PUSH, TOP_ROTATE)

__all__ = ["KINDS", "Scene", "feasible_choices", "make_primitive"]
