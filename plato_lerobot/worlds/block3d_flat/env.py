"""Block3D-Flat: a Franka Panda and one box on a walled tabletop (pybullet), after PLATO's BlockEnv3D.

The robot, tabletop, controller and goal generation are shared with Block3D-Platforms in
``worlds/panda/tabletop.py``; this file names the world's tasks.
"""

from __future__ import annotations

from plato_lerobot.worlds.panda.tabletop import PandaTabletopEnv, Task, push_tasks

TASKS = {
    **push_tasks(),
    "rotate_pos": Task(("rotate_pos",), "angle", "Grasp the block from the top and turn it counter-clockwise."),
    "rotate_neg": Task(("rotate_neg",), "angle", "Grasp the block from the top and turn it clockwise."),
}


class Block3DFlatEnv(PandaTabletopEnv):
    """A Franka Panda over a walled tabletop with one box (docs/reference.md, '3D worlds').

    ## Description
    pybullet (DIRECT; ``gui=True`` or ``render_mode="human"`` opens the GUI) at 10 Hz control,
    ``setTimeStep(0.02)`` x 5 per step with 40 internal substeps. The Panda of ``pybullet_data``
    (Franka hand) sits at (0.4, 0.5, 0) under operational-space torque control recomputed at 50 Hz
    (Kx 100, Kv 20, null-space posture Kq 3, gravity and Coriolis compensation). The table (0.9 x
    0.6 x 0.03 m slab, top at z = 0.285 m) and four 0.16 m walls around its near half are built
    procedurally; the robot passes through the walls, the box does not.

    ## Action Space
    ``Box(7)``: waypoint ``(x, y, z, roll, pitch, yaw, gripper)`` for the end-effector (the
    Franka grasp point between the finger pads), Euler in radians, gripper 0 (open) .. 255
    (closed). Each step the world moves the OSC set-point one speed-capped P-step toward it
    (the released P-law: gains (30, 30, 10), 0.4 m/s; orientation gain 30, 10 rad/s; gripper 20, 150/s).

    ## Observation Space
    ``Dict`` of float32 arrays:
    - ``agent_pos`` (15): ee position 3, ee Euler 3 (roll in [0, 2pi), yaw in [-3pi/2, pi/2):
      no wrap for a downward gripper), ee linear 3 and angular velocity 3, gripper 0..255,
      left / right finger-pad contact (0/1).
    - ``environment_state`` (15): box position 3, velocity 3, Euler 3 (pybullet roll-pitch-yaw),
      angular velocity 3, side lengths 3.
    - ``goal`` (15): the goal box state in task mode (same layout), zeros in free play.

    ``info["contact"]`` is any robot-box contact, ``info["is_success"]`` the task test at this step.

    ## Success Criteria
    Push tasks: box within 0.025 m of the goal position. Rotate tasks: box orientation within
    15 degrees (geodesic) of the goal's.

    ## Starting State
    Box sides uniform in [0.025, 0.055] m, mass uniform in [0.05, 0.15] kg (``fixed_mass=True``:
    the released 0.1 kg), yaw in [-45, 45] degrees, position uniform in the central 70 % of the
    surface; the gripper starts 0.35 m above a random point of the same area, pointing down
    (``randomize_robot_start=False``: rest pose). The scene settles; tilted or touching starts are
    redrawn, and in task mode so are starts where anything still moves. In task mode the world runs the task's scripted primitive once (no retreat), stores its
    waypoints as ``goal_demo`` and restores the exact start (pybullet ``saveState``/``restoreState``).
    Goals already met at the start are redrawn, so doing nothing never succeeds.

    ## Episode Termination
    Task mode: terminated on success, truncated after ``len(goal_demo) + 50`` steps. Always:
    truncated with ``info["blowup"] = True`` on NaNs or when the box leaves the table.

    ## Arguments
    - ``task``: push_forward, push_left, push_backward, push_right, rotate_pos (counter-clockwise
      seen from above), rotate_neg, or None for free play.
    - ``fixed_mass``, ``randomize_robot_start``, ``render_mode`` ("rgb_array", "human", or None:
      no rendering, the robot is loaded without visual meshes, resets twice as fast),
      ``render_size``, ``gui``; ``num_substeps`` (pybullet substeps per 0.02 s, released 40; fewer is
      faster but is not the released physics).
    """

    TASKS = TASKS
    PLATFORMS = False
    WORLD_NAME = "block3d_flat"
