"""Playroom3D: a Franka Panda, a desk, a drawer, a cabinet with a hinged door and one block (pybullet), after PLATO's DrawerPlayroomEnv3D.

The robot, controller, P-law, goal generation and snapshots are the Panda worlds' (``worlds/panda/tabletop.py``);
the furniture is ``worlds/playroom3d/furniture.py``. This file names the tasks, their success tests, the
task-dependent start (the block starts inside the drawer / cabinet for the "from" tasks) and the
released drawer "carry" rule (docs/reference.md, 'Playroom3D').
"""

from __future__ import annotations

import numpy as np
import pybullet

from plato_lerobot.worlds.base import Task
from plato_lerobot.worlds.panda.objects import BoxStart
from plato_lerobot.worlds.panda.robot import REST_Q
from plato_lerobot.worlds.panda.scene import FRAME_SKIP, NUM_SUBSTEPS
from plato_lerobot.worlds.panda.tabletop import PandaTabletopEnv, StartState
from plato_lerobot.worlds.playroom3d.furniture import (
    CABINET_Q,
    CARRY_SUBSTEPS,
    DRAWER_Q,
    Desk,
    Playroom,
    PlayroomStart,
    block_in_drawer,
)
from plato_lerobot.worlds.registry import WORLDS

# --- Success tests (docs/reference.md, 'Success tests') -------------------------------------------
NEAR, FAR = 0.025, 0.05  # m: push / to-cabinet, and to-drawer / from-cabinet / from-drawer
DRAWER_TOLERANCE = 0.02  # m of prismatic travel
CABINET_TOLERANCE = np.deg2rad(10.0)

# Order = the paper's Playroom3D table columns.
TASKS = {
    "push_left": Task(("push_left",), "position", "Push the block to the left.", NEAR),
    "push_right": Task(("push_right",), "position", "Push the block to the right.", NEAR),
    "cabinet_open": Task(("cabinet_open",), "cabinet", "Open the cabinet door by its handle.", CABINET_TOLERANCE),
    "cabinet_close": Task(("cabinet_close",), "cabinet", "Close the cabinet door by its handle.", CABINET_TOLERANCE),
    "drawer_open": Task(("drawer_open",), "drawer", "Pull the drawer open by its handle.", DRAWER_TOLERANCE),
    "drawer_close": Task(("drawer_close",), "drawer", "Push the drawer closed by its handle.", DRAWER_TOLERANCE),
    "to_cabinet": Task(("to_cabinet",), "position", "Put the block into the open cabinet.", NEAR),
    "to_drawer": Task(("to_drawer",), "position", "Put the block into the open drawer.", FAR),
    "from_cabinet": Task(("from_cabinet",), "position", "Take the block out of the cabinet onto the desk.", FAR),
    "from_drawer": Task(("from_drawer",), "position", "Take the block out of the drawer onto the desk.", FAR),
}
# Where the block starts for a task (free play and the other tasks: on the desk, as released).
TASK_STARTS = {"from_cabinet": "cabinet", "from_drawer": "drawer"}

_SPEC = WORLDS["playroom3d"]


class Playroom3DEnv(PandaTabletopEnv):
    """A Franka Panda at a desk with a drawer, a cabinet and one block (docs/reference.md, 'Playroom3D').

    ## Description
    pybullet at 10 Hz control (``setTimeStep(0.02)`` x 5 per step, 40 internal substeps), the Panda
    and its 50 Hz operational-space torque controller of the Block3D worlds. The furniture is built
    from primitives (the released meshes are not public): a 0.60 x 0.40 m desk (top at z = 0.285 m);
    a drawer under its front edge on a prismatic joint with 0.194 m of travel, pulled by a handle
    post; a cabinet on the desk's back right (the released 0.33 x 0.11 m interior, 0.20 m high)
    whose door turns on a vertical hinge, with a handle post near its free edge. No arena walls.
    The robot passes through the cabinet shell (as through the Block3D walls), not through the desk,
    drawer, door or block. A block resting in the drawer is glued to it (fixed constraint) once it
    has touched the drawer for 20 substeps since the robot last touched it, and released when the
    robot touches it (the released "carry" rule).

    ## Action Space
    ``Box(7)``: waypoint ``(x, y, z, roll, pitch, yaw, gripper)`` for the end-effector, Euler in
    radians, gripper 0 (open) .. 255 (closed), tracked by the released P-law (as Block3D).

    ## Observation Space
    ``Dict`` of float32 arrays:
    - ``agent_pos`` (15): as Block3D (ee pose, twist, gripper, finger-pad contacts).
    - ``environment_state`` (19): block position 3, velocity 3, Euler 3, angular velocity 3, side
      lengths 3; drawer joint position (m, 0 open .. 0.194 closed) and velocity; cabinet hinge angle
      (rad, 0 open .. pi/2 - 0.1 closed) and velocity.
    - ``goal`` (19): the goal object state in task mode (same layout), zeros in free play.

    ``info["contact"]`` is any contact of the robot with the block, the drawer or the cabinet door
    (handles included); the desk does not count.

    ## Success Criteria
    push_left / push_right, to_cabinet: block within 0.025 m of the goal position; to_drawer,
    from_cabinet, from_drawer: within 0.05 m; drawer_open / drawer_close: drawer joint within
    0.02 m of the goal's; cabinet_open / cabinet_close: hinge within 10 degrees of the goal's.

    ## Starting State
    The block as in Block3D (sides 0.025-0.055 m, yaw +-45 degrees, mass) in the released start box
    (fractions x in [-0.6, 0], y in [-0.2, 0.8] of the free desk top's half-extents); for
    from_drawer / from_cabinet it starts inside the drawer / cabinet instead. The drawer and the
    cabinet each start fully open or fully closed with probability 0.5. The gripper starts 0.35 m
    above a random point of the start box, pointing down (``randomize_robot_start=False``: rest
    pose). Starts that do not settle (block tilted, not resting, touched) are redrawn, and in task
    mode so are starts where anything still moves. In task mode the world runs the task's scripted primitive once (no retreat; redrawing starts where it is not
    feasible, e.g. to_drawer with the drawer closed), stores its waypoints as ``goal_demo`` and
    restores the exact start (pybullet ``saveState``/``restoreState``). Goals already met at the
    start are redrawn, so doing nothing never succeeds.

    ## Episode Termination
    Task mode: terminated on success, truncated after ``len(goal_demo) + 50`` steps. Always:
    truncated with ``info["blowup"] = True`` on NaNs or when the block leaves the desk and drawer.

    ## Arguments
    - ``task``: push_left, push_right, cabinet_open, cabinet_close, drawer_open, drawer_close,
      to_cabinet, to_drawer, from_cabinet, from_drawer, or None for free play.
    - ``fixed_mass``, ``randomize_robot_start``, ``render_mode``, ``render_size``, ``gui``,
      ``num_substeps``: as Block3D-Flat.
    """

    TASKS = TASKS
    WORLD_NAME = "playroom3d"
    # cabinet_open is feasible in about 5 % of starts (door closed, p = 0.5, and the block clear of
    # the door's sweep in about 1 of 10 of those): with the base's 100 attempts, 0.6 % of its resets
    # raised (seed 100019 among the first 20 evaluation seeds). Resets that succeeded within 100 are
    # unchanged: the same draws come first.
    GOAL_ATTEMPTS = 1000
    ENVIRONMENT_STATE_NAMES = list(_SPEC.environment_state_names)
    CAMERA_EYE, CAMERA_TARGET = (-0.25, 0.55, 0.85), (0.42, -0.02, 0.28)  # from the front left: desk, drawer, cabinet

    def __init__(
        self,
        task: str | None = None,
        fixed_mass: bool = False,
        randomize_robot_start: bool = True,
        render_mode: str | None = "rgb_array",
        render_size: int = 200,
        gui: bool = False,
        num_substeps: int = NUM_SUBSTEPS,
    ):
        self._start_in = TASK_STARTS.get(task, "free")
        self._carry: int | None = None  # constraint gluing the block to the drawer
        self._carry_substeps = 0  # drawer contact since the robot last touched the block
        super().__init__(task, fixed_mass, randomize_robot_start, render_mode, render_size, gui, num_substeps)

    # --- The furniture (PandaTabletopEnv hooks) --------------------------------------------------
    def _make_scene(self) -> Desk:
        return Desk()

    tracked_parts = staticmethod(Playroom.tracked_parts)

    def _make_object(self) -> Playroom:
        return Playroom(self._start_in)

    def _placeholder_start(self) -> StartState:
        box = BoxStart((0.33, 0.03, 0.31), 0.0, (0.04, 0.04, 0.04), 0.1)
        return StartState(tuple(REST_Q), PlayroomStart(box, False, False))

    def _connect_objects(self) -> None:
        self.object.ignore(self.bullet, [self.table, *self.walls])
        self._carry, self._carry_substeps = None, 0  # resetSimulation removed any constraint

    def _contact_bodies(self) -> list[int]:
        return self.object.bodies

    @property
    def drawer(self) -> int | None:
        return self.object.drawer

    @property
    def cabinet(self) -> int | None:
        return self.object.cabinet

    # --- The drawer carry rule (docs/reference.md, 'Playroom3D') --------------------------------
    def _apply_action(self, action: np.ndarray) -> None:
        super()._apply_action(action)
        self._update_carry()

    def _update_carry(self) -> None:
        """Checked once per env step (5 substeps), so the 20-substep count advances in steps of 5."""
        b, box = self.bullet, self.object.box.body
        if b.getContactPoints(bodyA=self.robot.body, bodyB=box):
            self._unglue()
            self._carry_substeps = 0
            return
        if self._carry is not None:
            return
        pos = np.array(b.getBasePositionAndOrientation(box)[0])
        drawer_q = b.getJointState(self.object.drawer, 0)[0]
        if block_in_drawer(pos, drawer_q) and b.getContactPoints(bodyA=box, bodyB=self.object.drawer):
            self._carry_substeps += FRAME_SKIP
            if self._carry_substeps > CARRY_SUBSTEPS:
                self._glue()

    def _glue(self) -> None:
        b, box, drawer = self.bullet, self.object.box.body, self.object.drawer
        link_pos, link_orn = b.getLinkState(drawer, 0)[:2]
        box_pos, box_orn = b.getBasePositionAndOrientation(box)
        inv_pos, inv_orn = b.invertTransform(link_pos, link_orn)
        rel_pos, rel_orn = b.multiplyTransforms(inv_pos, inv_orn, box_pos, box_orn)
        self._carry = b.createConstraint(
            drawer, 0, box, -1, pybullet.JOINT_FIXED, [0, 0, 0], rel_pos, [0, 0, 0], parentFrameOrientation=rel_orn
        )

    def _unglue(self) -> None:
        if self._carry is not None:
            self.bullet.removeConstraint(self._carry)
            self._carry = None

    @property
    def carrying(self) -> bool:
        """Whether the block is glued to the drawer now."""
        return self._carry is not None

    # --- Snapshots carry the glue state too (restoreState does not touch constraints) ----------
    def _snapshot(self, start):
        return super()._snapshot(start), self._carry_substeps, self._carry is not None

    def _restore(self, snapshot) -> None:
        state, substeps, carried = snapshot
        self._unglue()
        super()._restore(state)
        self._carry_substeps = substeps
        if carried:
            self._glue()

    def _discard(self, snapshot) -> None:
        super()._discard(snapshot[0])

    # --- Success ------------------------------------------------------------------------------
    def is_success(self, object_state: np.ndarray, goal: np.ndarray) -> bool:
        """Block position within the task's tolerance, or the drawer / cabinet joint within it."""
        criterion = self.task_spec.criterion
        if criterion in ("drawer", "cabinet"):
            index = DRAWER_Q if criterion == "drawer" else CABINET_Q
            return bool(abs(object_state[index] - goal[index]) < self.task_spec.tolerance)
        return super().is_success(object_state, goal)
