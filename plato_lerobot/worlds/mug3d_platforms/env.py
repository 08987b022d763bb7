"""Mug3D-Platforms: Block3D-Platforms with a procedural mug as the only object, after PLATO's ``--use_platform --use_mug``.

The robot, tabletop, platforms, controller and goal generation are Block3D-Platforms' (``worlds/panda/tabletop.py``);
the mug is :class:`~plato_lerobot.worlds.panda.objects.Mug`, its primitives ``worlds/mug3d_platforms/primitives.py``.
"""

from __future__ import annotations

from plato_lerobot.worlds.panda.objects import MUG_YAW_RANGES, Mug
from plato_lerobot.worlds.panda.scene import NUM_SUBSTEPS, START_FRACTION_MUG
from plato_lerobot.worlds.panda.tabletop import PandaTabletopEnv, Task
from plato_lerobot.worlds.registry import WORLDS

_SPEC = WORLDS["mug3d_platforms"]

DIRECTIONS = ("forward", "left", "backward", "right")
# The paper's table columns, in order. A push goal is made by the released handle-grasp drag
# (`mug_grasp_move`, named pull_*), so its task keeps the paper's name and its primitive the released one.
TASKS = {
    **{f"push_{d}": Task((f"pull_{d}",), "position", f"Grasp the mug by its handle and drag it {d}.") for d in DIRECTIONS},
    "rotate_pos": Task(("rotate_pos",), "angle", "Grasp the mug by its handle and turn it counter-clockwise."),
    "rotate_neg": Task(("rotate_neg",), "angle", "Grasp the mug by its handle and turn it clockwise."),
    **{f"lift_{d}": Task((f"lift_{d}",), "position", f"Lift the mug by its handle onto the {d} platform.") for d in DIRECTIONS},
}  # fmt: skip


class Mug3DPlatformsEnv(PandaTabletopEnv):
    """A Franka Panda, the platforms tabletop of Block3D-Platforms and one mug (docs/reference.md, 'Mug3D-Platforms').

    ## Description
    pybullet at 10 Hz control (``setTimeStep(0.02)`` x 5 per step, 40 internal substeps), the Panda
    of ``pybullet_data`` (Franka hand) under the 50 Hz operational-space torque controller, the
    walled table with four platforms 0.04 m high along the walls (the robot passes through walls and
    platforms, the mug does not): all as :class:`~plato_lerobot.worlds.block3d_platforms.env.Block3DPlatformsEnv`.
    The only object is a mug built procedurally (the released asset is pybullet_data's
    ``mug.urdf``, whose mesh this rebuild does not use): an open cylinder of 12 box staves on a round
    bottom, and a rectangular loop handle on its local +y side; every length is a multiple of its
    scale s (height s, outer radius 0.3 s, handle out to 0.86 s).

    ## Action Space
    ``Box(7)``: waypoint ``(x, y, z, roll, pitch, yaw, gripper)`` for the end-effector, Euler in
    radians, gripper 0 (open) .. 255 (closed), tracked by the released speed-capped P-law, as in
    Block3D-Flat.

    ## Observation Space
    ``Dict`` of float32 arrays:
    - ``agent_pos`` (15): as in Block3D-Flat (ee pose, twist, gripper, finger contacts).
    - ``environment_state`` (15): mug position 3 (the centre of its bottom, the released asset's
      origin), velocity 3, Euler 3 (pybullet roll-pitch-yaw), angular velocity 3, and its scale s
      three times in the size entries (the released ``objects/size``).
    - ``goal`` (15): the goal mug state in task mode (same layout), zeros in free play.

    ``info["contact"]`` is any robot-mug contact, ``info["is_success"]`` the task test at this step.

    ## Success Criteria
    Push (the released handle-grasp drag) and lift tasks: mug within 0.025 m of the goal position.
    Rotate tasks: mug orientation within 15 degrees (geodesic) of the goal's.

    ## Starting State
    Scale s uniform in [0.05, 0.09] m, mass uniform in [0.01, 0.05] kg (``fixed_mass=True``: the
    released 0.1 kg), friction 1.0, yaw uniform in ``yaw_range``, position uniform in the central 45 %
    of the surface; the gripper starts 0.35 m above a random point of that area, pointing down
    (``randomize_robot_start=False``: rest pose). The scene settles; tilted or touching starts are
    redrawn, and in task mode so are starts where anything still moves. In task mode the world runs the task's scripted primitive once (no retreat), stores
    its waypoints as ``goal_demo`` and restores the exact start (pybullet ``saveState``/``restoreState``);
    goals already met at the start are redrawn, so doing nothing never succeeds.

    ## Episode Termination
    Task mode: terminated on success, truncated after ``len(goal_demo) + 50`` steps. Always:
    truncated with ``info["blowup"] = True`` on NaNs or when the mug leaves the table.

    ## Arguments
    - ``task``: push_forward, push_left, push_backward, push_right (drag by the handle; position),
      rotate_pos (counter-clockwise seen from above), rotate_neg (angle), lift_forward, lift_left,
      lift_backward, lift_right (onto the platform in that direction, or from a platform back to the
      table; position), or None for free play.
    - ``yaw_range``: ``"full"`` (default; initial yaw in [-pi, pi), the paper's main table and its
      (S+) evaluation) or ``"subset"`` (yaw in [-pi/4, pi/4], the paper's (S) 90-degree training cut).
      Record (S) play with ``plato-record --world mug3d_platforms --yaw-range subset`` and evaluate
      the same checkpoint with both values (``--env.yaw_range``).
    - ``fixed_mass``, ``randomize_robot_start``, ``render_mode``, ``render_size``, ``gui``,
      ``num_substeps``: as for :class:`~plato_lerobot.worlds.block3d_flat.env.Block3DFlatEnv`.
    """

    TASKS = TASKS
    PLATFORMS = True
    START_FRACTION = START_FRACTION_MUG
    WORLD_NAME = "mug3d_platforms"
    AGENT_POS_NAMES = list(_SPEC.agent_pos_names)
    ENVIRONMENT_STATE_NAMES = list(_SPEC.environment_state_names)
    ACTION_NAMES = list(_SPEC.action_names)

    def __init__(
        self,
        task: str | None = None,
        yaw_range: str = "full",
        fixed_mass: bool = False,
        randomize_robot_start: bool = True,
        render_mode: str | None = "rgb_array",
        render_size: int = 200,
        gui: bool = False,
        num_substeps: int = NUM_SUBSTEPS,
    ):
        if yaw_range not in MUG_YAW_RANGES:
            raise ValueError(f"yaw_range must be one of {sorted(MUG_YAW_RANGES)}, got {yaw_range!r}.")
        self.yaw_range = yaw_range
        super().__init__(task, fixed_mass, randomize_robot_start, render_mode, render_size, gui, num_substeps)

    tracked_parts = staticmethod(Mug.tracked_parts)

    def _make_object(self) -> Mug:
        return Mug(self.yaw_range)

    @property
    def mug(self) -> int | None:
        """pybullet id of the mug (None before reset / after close)."""
        return self.object.body
