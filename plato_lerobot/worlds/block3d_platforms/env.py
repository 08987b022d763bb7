"""Block3D-Platforms: Block3D-Flat plus four 0.04 m platforms along the walls, after PLATO's PlatformBlockEnv3D."""

from __future__ import annotations

from plato_lerobot.worlds.panda.tabletop import PandaTabletopEnv, Task, push_tasks

TASKS = {
    **push_tasks(),
    **{f"lift_{d}": Task((f"lift_{d}",), "position", f"Grasp the block and place it on the {d} platform.")
       for d in ("forward", "left", "backward", "right")},
}  # fmt: skip


class Block3DPlatformsEnv(PandaTabletopEnv):
    """Block3D-Flat plus four platforms 0.04 m high along the walls.

    Released geometry: docs/reference.md, 'Table, walls and platforms'.

    Same robot, controller, action, observation, success and termination as
    :class:`~plato_lerobot.worlds.block3d_flat.env.Block3DFlatEnv`. The platforms (0.08 m wide, top 0.04 m above the surface) are static
    boxes the robot passes through; the box starts in the central 50 % of the surface.

    ## Arguments
    - ``task``: push_forward, push_left, push_backward, push_right (position), lift_forward,
      lift_left, lift_backward, lift_right (grasp the box and place it on the platform in that
      direction; position), or None for free play.
    - as for :class:`~plato_lerobot.worlds.block3d_flat.env.Block3DFlatEnv`.
    """

    TASKS = TASKS
    PLATFORMS = True
    WORLD_NAME = "block3d_platforms"
