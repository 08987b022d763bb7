"""Shared 3D base: a Franka Panda over a procedural tabletop in pybullet, under operational-space torque control.

Everything of the released ``BlockEnv3D`` / ``RobotBulletEnv`` that the two block worlds share
(docs/reference.md, '3D worlds'): the simulation parameters, the Panda (``pybullet_data/franka_panda/panda.urdf``
with the Franka hand; the authors' Robotiq variant is not public), the table slab and its four walls
(optionally the four platforms), one randomised box, the 50 Hz OSC torque controller, the
waypoint P-law, observations, contact, success and goal generation. The worlds themselves
(``block3d.py``) only name their tasks and whether they have platforms.

Deliberate choices (also in ``docs/notes.md``, "3D worlds"):

- The end-effector point is the Franka hand's ``panda_grasptarget`` (between the finger pads),
  so the released "gripper tip" and the action's ee position are the same point.
- Rest/null-space posture ``(-pi/2, -pi/4, 0, -3pi/4, 0, pi/2, pi/4)``: the released rest pose with
  joint 7 turned by +pi/4 because the Franka hand is mounted at -45 degrees; it points the gripper
  down at Euler ``(pi, 0, -pi/2)`` like the released one.
- Euler angles (pybullet's roll-pitch-yaw = scipy "xyz") are reported on a chart centred on the
  downward, outward gripper: roll in [0, 2pi), yaw in [-3pi/2, pi/2). A downward gripper has roll
  close to pi, so with this chart neither roll (which flips between +pi and -pi in the default chart)
  nor the yaws the primitives use (within +-90 degrees of -pi/2) ever cross a wrap, and targets never
  jump by 2pi. The controller turns actions into quaternions, so any 2pi-equivalent target works.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import weakref
import sys
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import pybullet
import pybullet_data
from gymnasium import spaces
from pybullet_utils import bullet_client

from plato_lerobot import features as F
from plato_lerobot.envs import play_observation_space

# --- Simulation (docs/reference.md, '3D simulation') -------------------------------------
TIME_STEP = 0.02  # s per stepSimulation
FRAME_SKIP = 5  # stepSimulation calls per env step -> 10 Hz control, 50 Hz torque updates
DT = TIME_STEP * FRAME_SKIP
NUM_SUBSTEPS = 40  # pybullet internal substeps (0.5 ms)
SOLVER_ITERATIONS = 40
GRAVITY = -9.81
SETTLE_SIM_STEPS = 10  # stepSimulation calls after a reset (released code)
START_SETTLE_STEPS = 5  # extra env steps holding still, so the box is at rest when the episode starts

# --- Robot ('3D robot'; here the Franka hand) --------------------------------------------
ROBOT_BASE = (0.4, 0.5, 0.0)
ARM_JOINTS = tuple(range(7))
FINGER_JOINTS = (9, 10)
MOVABLE_JOINTS = ARM_JOINTS + FINGER_JOINTS
EE_LINK = 11  # panda_grasptarget, between the finger pads
FINGER_LINKS = (9, 10)  # left, right finger (their pads)
REST_Q = np.array([-np.pi / 2, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
ARM_DAMPING = (0.1, 0.05, 0.04, 0.01, 0.01, 0.01, 0.01)
FINGER_DAMPING = 0.01
EFFORT_LIMITS = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
FINGER_OPEN = 0.04  # m per finger (URDF upper limit); 0 = closed
FINGER_FORCE = 20.0  # N, URDF effort limit of the Franka fingers
FINGER_FRICTION = 1.5
DOWN_EULER = np.array([np.pi, 0.0, -np.pi / 2])  # gripper pointing down, released start orientation
START_HEIGHT = 0.35  # m above the surface for a randomised robot start

# --- Controller ('3D controller': os_torque_control_panda_cfg, xddot_pid) ----------------
KX, KV = 100.0, 20.0
KQ = 3.0
KQD = 2.0 * np.sqrt(KQ)
OSC_REGULARISATION = 1e-6 * np.eye(6)  # keeps the operational-space inertia invertible near singularities

# --- Waypoint P-law ('Waypoint actions and the P-law'; uniform-velocity mode) -------------
KP = np.array([30.0, 30.0, 10.0])
MAX_SPEED = 0.4  # m/s
KO = 30.0
MAX_ANGULAR_SPEED = 10.0  # rad/s
KG = 20.0
MAX_GRIPPER_SPEED = 150.0  # units/s
GRIPPER_CLOSED = 255.0

# --- Table, walls, platforms ('Table, walls and platforms') --------------------------------
TABLE_TOP_Z = 0.285
SLAB_CENTER = (0.42, -0.10, TABLE_TOP_Z - 0.015)
SLAB_HALF_EXTENTS = (0.30, 0.45, 0.015)
SURFACE_CENTER = np.array([0.420, 0.1278, TABLE_TOP_Z])
SURFACE_BOUNDS = np.array([0.6128, 0.4556])  # usable half of the table nearest the robot (x, y lengths)
SURFACE_FRICTION = 0.4
WALL_THICKNESS, WALL_HEIGHT, WALL_Z_OFFSET = 0.02, 0.16, 0.04
PLATFORM_WIDTH, PLATFORM_HEIGHT, PLATFORM_Z_OFFSET = 0.08, 0.16 / 3, 0.04 / 3
PLATFORM_TOP_Z = TABLE_TOP_Z + PLATFORM_Z_OFFSET + PLATFORM_HEIGHT / 2  # 0.04 m above the surface

# --- Object ('3D object and robot start') -------------------------------------------------
BOX_SIZE_RANGE = (0.025, 0.055)  # each side, m
BOX_MASS_RANGE = (0.05, 0.15)  # kg, randomised as the paper says
RELEASED_BOX_MASS = 0.1  # what the released code simulates (fixed_mass=True)
BOX_YAW_RANGE = (-np.pi / 4, np.pi / 4)
START_FRACTION_FLAT, START_FRACTION_PLATFORMS = 0.7, 0.5
MAX_START_TILT = np.deg2rad(5.0)

# --- Evaluation ('Evaluation') ------------------------------------------------------------
POSITION_TOLERANCE = 0.025
ANGLE_TOLERANCE = np.deg2rad(15.0)
EXTRA_EVAL_STEPS = 50
GOAL_ATTEMPTS = 100
FALL_MARGIN = 0.05  # m: an object this far below the surface or outside the walls has escaped

AGENT_POS_NAMES = [
    "ee_x", "ee_y", "ee_z", "ee_roll", "ee_pitch", "ee_yaw", "ee_vx", "ee_vy", "ee_vz",
    "ee_wx", "ee_wy", "ee_wz", "gripper", "finger_left_contact", "finger_right_contact",
]  # fmt: skip
ENVIRONMENT_STATE_NAMES = [
    "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "wx", "wy", "wz", "size_x", "size_y", "size_z",
]  # fmt: skip
ACTION_NAMES = ["target_x", "target_y", "target_z", "target_roll", "target_pitch", "target_yaw", "target_gripper"]


@dataclass(frozen=True)
class Task:
    """An evaluation task: the goal is made by one primitive named in ``primitive_names``."""

    primitive_names: tuple[str, ...]
    criterion: str  # "position" (0.025 m) or "angle" (15 degrees)
    description: str


@dataclass(frozen=True)
class StartState:
    """Everything a reset draws; building the world from it reproduces the start exactly."""

    robot_q: tuple[float, ...]  # 7 arm joints (gripper open)
    box_pos: tuple[float, float, float]
    box_yaw: float
    box_size: tuple[float, float, float]
    box_mass: float


@contextlib.contextmanager
def _quiet_stdout():
    """Silence C-level prints to stdout (pybullet's connection and "switched solver" banners)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


# --- Small rotation helpers (pybullet quaternions are x, y, z, w) --------------------------


def quat_multiply(a, b) -> np.ndarray:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ])  # fmt: skip


def quat_conjugate(q) -> np.ndarray:
    return np.array([-q[0], -q[1], -q[2], q[3]])


def quat_to_rotvec(q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q[3] < 0:
        q = -q
    s = np.linalg.norm(q[:3])
    if s < 1e-12:
        return 2.0 * q[:3]
    return q[:3] / s * (2.0 * np.arctan2(s, q[3]))


def rotvec_to_quat(v) -> np.ndarray:
    angle = np.linalg.norm(v)
    if angle < 1e-12:
        return np.array([v[0] / 2, v[1] / 2, v[2] / 2, 1.0])
    axis = np.asarray(v) / angle
    return np.array([*(axis * np.sin(angle / 2)), np.cos(angle / 2)])


def orientation_error(target_quat, quat) -> np.ndarray:
    """World-frame rotation vector that turns ``quat`` into ``target_quat`` (shortest way)."""
    return quat_to_rotvec(quat_multiply(target_quat, quat_conjugate(quat)))


def quat_angle(a, b) -> float:
    """Geodesic angle between two orientations (docs/reference.md, 'Success tests')."""
    return float(2.0 * np.arccos(min(1.0, abs(float(np.dot(a, b))))))


def euler_to_quat(euler) -> np.ndarray:
    return np.array(pybullet.getQuaternionFromEuler([float(x) for x in euler]))


def ee_euler(quat) -> np.ndarray:
    """pybullet roll-pitch-yaw on the gripper chart: roll in [0, 2pi), yaw in [-3pi/2, pi/2)."""
    roll, pitch, yaw = pybullet.getEulerFromQuaternion(quat)
    return np.array([roll % (2 * np.pi), pitch, (yaw + 1.5 * np.pi) % (2 * np.pi) - 1.5 * np.pi])


def clip_norm(v, max_norm: float) -> np.ndarray:
    n = np.linalg.norm(v)
    return v * (max_norm / n) if n > max_norm else v


def push_tasks() -> dict[str, Task]:
    """The four push tasks both block worlds have (docs/reference.md, 'Evaluation tasks')."""
    return {f"push_{d}": Task((f"push_{d}",), "position", f"Push the block {d}.") for d in ("forward", "left", "backward", "right")}


def is_success(task: Task, object_state: np.ndarray, goal: np.ndarray) -> bool:
    """Object within 0.025 m of the goal position, or within 15 degrees of its orientation."""
    if task.criterion == "position":
        return bool(np.linalg.norm(object_state[0:3] - goal[0:3]) < POSITION_TOLERANCE)
    return quat_angle(euler_to_quat(object_state[6:9]), euler_to_quat(goal[6:9])) < ANGLE_TOLERANCE


def platform_boxes() -> list[tuple[np.ndarray, np.ndarray]]:
    """(centre, half extents) of the four platforms along the inside of the walls."""
    cx, cy, z = SURFACE_CENTER
    bx, by = SURFACE_BOUNDS / 2
    w, zc = PLATFORM_WIDTH / 2, z + PLATFORM_Z_OFFSET
    h = PLATFORM_HEIGHT / 2
    return [
        (np.array([cx, cy + by - w, zc]), np.array([bx, w, h])),
        (np.array([cx, cy - by + w, zc]), np.array([bx, w, h])),
        (np.array([cx + bx - w, cy, zc]), np.array([w, by, h])),
        (np.array([cx - bx + w, cy, zc]), np.array([w, by, h])),
    ]


class PandaTabletopEnv(gym.Env):
    """Base of the 3D block worlds; subclasses set ``TASKS``, ``PLATFORMS`` and ``WORLD_NAME``."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": F.FPS}
    AGENT_POS_NAMES, ENVIRONMENT_STATE_NAMES, ACTION_NAMES = AGENT_POS_NAMES, ENVIRONMENT_STATE_NAMES, ACTION_NAMES
    TASKS: dict[str, Task] = {}
    PLATFORMS = False
    WORLD_NAME = "block3d"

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
        if task is not None and task not in self.TASKS:
            raise ValueError(f"Unknown {type(self).__name__} task {task!r}; choose one of {sorted(self.TASKS)} or None for free play.")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}.")
        self.task = task
        self.task_spec = self.TASKS[task] if task else None
        self.fixed_mass = fixed_mass
        self.randomize_robot_start = randomize_robot_start
        self.render_mode = render_mode
        self.render_size = render_size
        self.gui = gui or render_mode == "human"
        self.num_substeps = num_substeps  # released 40; fewer is faster but is not the released physics

        self.observation_space = play_observation_space(len(AGENT_POS_NAMES), len(ENVIRONMENT_STATE_NAMES))
        low = np.array([-1.0, -1.0, 0.0, -2 * np.pi, -2 * np.pi, -2 * np.pi, 0.0], np.float32)
        high = np.array([2.0, 2.0, 1.5, 2 * np.pi, 2 * np.pi, 2 * np.pi, GRIPPER_CLOSED], np.float32)
        self.action_space = spaces.Box(low, high, dtype=np.float32)
        self.goal = np.zeros(len(ENVIRONMENT_STATE_NAMES), np.float32)
        self.goal_demo = np.zeros((0, len(ACTION_NAMES)), np.float32)
        self.max_steps: int | None = None
        self.bullet: bullet_client.BulletClient | None = None
        self.robot = self.box = None
        self.walls: list[int] = []
        _LIVE_ENVS.add(self)

    @property
    def task_description(self) -> str:
        return self.task_spec.description if self.task_spec else "Free play."

    # --- Physics setup -------------------------------------------------------------------
    def _connect(self) -> bullet_client.BulletClient:
        if self.bullet is None:
            with _quiet_stdout():  # pybullet prints "argv[0]=" on every connection
                self.bullet = bullet_client.BulletClient(connection_mode=pybullet.GUI if self.gui else pybullet.DIRECT)
            self.bullet.setAdditionalSearchPath(pybullet_data.getDataPath())
            if self.gui:
                self.bullet.configureDebugVisualizer(pybullet.COV_ENABLE_GUI, 0)
                self.bullet.resetDebugVisualizerCamera(0.9, 180.0, -35.0, SURFACE_CENTER.tolist())
        return self.bullet

    def _set_engine_parameters(self, b) -> None:
        """Released values (docs/reference.md, '3D simulation'), set on every build.

        ``resetSimulation`` would silently restore 50 iterations.
        """
        b.setPhysicsEngineParameter(
            fixedTimeStep=TIME_STEP,
            numSubSteps=self.num_substeps,
            numSolverIterations=SOLVER_ITERATIONS,
            globalCFM=1e-6,
            enableConeFriction=1,
            contactBreakingThreshold=0.001,
            allowedCcdPenetration=0.0,
        )
        with _quiet_stdout():  # resetSimulation restores the default solver; pybullet prints on every switch
            b.setPhysicsEngineParameter(constraintSolverType=pybullet.CONSTRAINT_SOLVER_LCP_DANTZIG)
        b.setGravity(0.0, 0.0, GRAVITY)

    def _static_box(self, b, centre, half_extents, color) -> int:
        collision = b.createCollisionShape(pybullet.GEOM_BOX, halfExtents=list(half_extents))
        visual = b.createVisualShape(pybullet.GEOM_BOX, halfExtents=list(half_extents), rgbaColor=color)
        # A static rigid body rather than a fixed-base multibody: its solver terms are exact zeros either way
        # (bit-identical trajectories, checked), but Bullet no longer integrates and re-bounds it 200x a step.
        body = b.createMultiBody(0.0, collision, visual, list(centre), useMaximalCoordinates=True)
        b.changeDynamics(body, -1, lateralFriction=SURFACE_FRICTION, rollingFriction=SURFACE_FRICTION,
                         spinningFriction=SURFACE_FRICTION, contactStiffness=1.0, contactDamping=0.9)
        return body

    def _build_tabletop(self, b) -> None:
        """Slab, four walls on the surface edges, optional four platforms (robot passes through both)."""
        self.table = self._static_box(b, SLAB_CENTER, SLAB_HALF_EXTENTS, [0.72, 0.6, 0.45, 1])
        cx, cy, z = SURFACE_CENTER
        bx, by = SURFACE_BOUNDS / 2
        t, h, zc = WALL_THICKNESS / 2, WALL_HEIGHT / 2, z + WALL_Z_OFFSET
        walls = [((cx, cy + by, zc), (bx, t, h)), ((cx, cy - by, zc), (bx, t, h)),
                 ((cx + bx, cy, zc), (t, by, h)), ((cx - bx, cy, zc), (t, by, h))]  # fmt: skip
        self.walls = [self._static_box(b, c, e, [0.5, 0.5, 0.5, 1]) for c, e in walls]
        if self.PLATFORMS:
            self.walls += [self._static_box(b, c, e, [0.45, 0.55, 0.7, 1]) for c, e in platform_boxes()]

    def _build_world(self, start: StartState) -> None:
        """Reset the simulation, build everything from ``start`` and let it settle (deterministic)."""
        b = self._connect()
        if self.gui:
            b.configureDebugVisualizer(pybullet.COV_ENABLE_RENDERING, 0)
        b.resetSimulation()
        self._set_engine_parameters(b)
        self._build_tabletop(b)
        # Visual meshes only feed the renderer; without one, skipping them halves a reset (physics unchanged).
        flags = pybullet.URDF_IGNORE_VISUAL_SHAPES if self.render_mode is None and not self.gui else 0
        self.robot = b.loadURDF("franka_panda/panda.urdf", ROBOT_BASE, useFixedBase=True, flags=flags)
        for joint, damping in zip(ARM_JOINTS, ARM_DAMPING):
            b.changeDynamics(self.robot, joint, jointDamping=damping)
        for joint in FINGER_JOINTS:
            b.changeDynamics(self.robot, joint, jointDamping=FINGER_DAMPING, lateralFriction=FINGER_FRICTION)
        for link in range(-1, b.getNumJoints(self.robot)):
            for wall in self.walls:
                b.setCollisionFilterPair(self.robot, wall, link, -1, 0)
        for joint, q in zip(ARM_JOINTS, start.robot_q):
            b.resetJointState(self.robot, joint, q)
        for joint in FINGER_JOINTS:
            b.resetJointState(self.robot, joint, FINGER_OPEN)
        b.setJointMotorControlArray(self.robot, list(ARM_JOINTS), pybullet.VELOCITY_CONTROL, forces=[0.0] * 7)

        half = [s / 2 for s in start.box_size]
        collision = b.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
        visual = b.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=[0.85, 0.25, 0.2, 1])
        orn = b.getQuaternionFromEuler([0.0, 0.0, start.box_yaw])
        self.box = b.createMultiBody(start.box_mass, collision, visual, list(start.box_pos), orn)
        self.box_size = np.asarray(start.box_size, np.float32)
        self.box_mass = start.box_mass
        if self.gui:
            b.configureDebugVisualizer(pybullet.COV_ENABLE_RENDERING, 1)

        self._read_robot()
        hold = (self.ee_pos.copy(), self.ee_quat.copy(), 0.0)
        for _ in range(SETTLE_SIM_STEPS):
            self._control(*hold)
            b.stepSimulation()
        for _ in range(START_SETTLE_STEPS):
            self._simulate(*hold)

    def _start_box(self) -> tuple[np.ndarray, np.ndarray]:
        """Low and high xy corners of the object start box (docs/reference.md, '3D object and robot start')."""
        fraction = START_FRACTION_PLATFORMS if self.PLATFORMS else START_FRACTION_FLAT
        half = fraction * SURFACE_BOUNDS / 2
        return SURFACE_CENTER[:2] - half, SURFACE_CENTER[:2] + half

    def _draw_start(self) -> StartState:
        rng = self.np_random
        size = rng.uniform(*BOX_SIZE_RANGE, size=3)
        low, high = self._start_box()
        xy = rng.uniform(low, high)
        yaw = float(rng.uniform(*BOX_YAW_RANGE))
        mass = RELEASED_BOX_MASS if self.fixed_mass else float(rng.uniform(*BOX_MASS_RANGE))
        robot_q = tuple(REST_Q)
        if self.randomize_robot_start:
            robot_q = self._robot_start_q(rng.uniform(low, high))
        pos = (float(xy[0]), float(xy[1]), float(TABLE_TOP_Z + size[2] / 2 + 0.001))
        return StartState(robot_q, pos, yaw, tuple(float(s) for s in size), mass)

    def _robot_start_q(self, xy: np.ndarray) -> tuple[float, ...]:
        """Released robot start: IK-place the gripper above ``xy`` at surface + 0.35 m, pointing down."""
        b = self._connect()
        if self.robot is None:
            self._build_world(StartState(tuple(REST_Q), (0.42, 0.13, 0.3), 0.0, (0.04, 0.04, 0.04), 0.1))
        for joint, q in zip(ARM_JOINTS, REST_Q):
            b.resetJointState(self.robot, joint, q)
        target = [float(xy[0]), float(xy[1]), TABLE_TOP_Z + START_HEIGHT]
        lower = [b.getJointInfo(self.robot, j)[8] for j in MOVABLE_JOINTS]
        upper = [b.getJointInfo(self.robot, j)[9] for j in MOVABLE_JOINTS]
        q = b.calculateInverseKinematics(
            self.robot, EE_LINK, target, euler_to_quat(DOWN_EULER).tolist(), lowerLimits=lower, upperLimits=upper,
            jointRanges=[u - lo for u, lo in zip(upper, lower)], restPoses=[*REST_Q, FINGER_OPEN, FINGER_OPEN],
            maxNumIterations=200, residualThreshold=1e-6,
        )
        return tuple(float(x) for x in q[:7])

    def _start_is_valid(self) -> bool:
        """The settled box is upright, at rest on the surface, and the robot does not touch it."""
        state = self.object_state()
        tilt = quat_angle(euler_to_quat(state[6:9]), euler_to_quat([0, 0, state[8]]))
        on_surface = abs(state[2] - (TABLE_TOP_Z + state[14] / 2)) < 0.005
        return tilt < MAX_START_TILT and on_surface and not self.in_contact() and not self._escaped()

    def _draw_valid_start(self) -> StartState:
        while True:
            start = self._draw_start()
            self._build_world(start)
            if self._start_is_valid():
                return start

    # --- Control -----------------------------------------------------------------------------
    def _read_robot(self) -> None:
        b = self.bullet
        states = b.getJointStates(self.robot, MOVABLE_JOINTS)
        self.q = np.array([s[0] for s in states])
        self.qd = np.array([s[1] for s in states])
        link = b.getLinkState(self.robot, EE_LINK, computeLinkVelocity=1, computeForwardKinematics=1)
        self.ee_pos, self.ee_quat = np.array(link[0]), np.array(link[1])
        self.ee_vel, self.ee_angvel = np.array(link[6]), np.array(link[7])

    def _control(self, target_pos: np.ndarray, target_quat: np.ndarray, gripper: float) -> None:
        """One 50 Hz OSC torque update ('3D controller') toward the set-point, fingers by position control.

        ``tau = J^T M_x (Kx e - Kv xdot) + N^T M (Kq (q_rest - q) - Kqd qdot) + ID(q, qdot)``
        """
        b = self.bullet
        self._read_robot()
        q, qd = self.q.tolist(), self.qd.tolist()
        zeros = [0.0] * len(MOVABLE_JOINTS)
        jac_lin, jac_ang = b.calculateJacobian(self.robot, EE_LINK, [0.0, 0.0, 0.0], q, qd, zeros)
        jac = np.vstack([np.array(jac_lin)[:, :7], np.array(jac_ang)[:, :7]])
        mass = np.array(b.calculateMassMatrix(self.robot, q))[:7, :7]
        mass_inv = np.linalg.inv(mass)
        op_mass = np.linalg.inv(jac @ mass_inv @ jac.T + OSC_REGULARISATION)
        error = np.concatenate([target_pos - self.ee_pos, orientation_error(target_quat, self.ee_quat)])
        twist = np.concatenate([self.ee_vel, self.ee_angvel])
        tau_task = jac.T @ (op_mass @ (KX * error - KV * twist))
        jac_bar = mass_inv @ jac.T @ op_mass
        null = np.eye(7) - jac.T @ jac_bar.T
        tau_null = null @ (mass @ (KQ * (REST_Q - self.q[:7]) - KQD * self.qd[:7]))
        tau_bias = np.array(b.calculateInverseDynamics(self.robot, q, qd, zeros))[:7]
        tau = np.clip(tau_task + tau_null + tau_bias, -EFFORT_LIMITS, EFFORT_LIMITS)
        b.setJointMotorControlArray(self.robot, list(ARM_JOINTS), pybullet.TORQUE_CONTROL, forces=tau.tolist())
        finger = FINGER_OPEN * (1.0 - np.clip(gripper, 0.0, GRIPPER_CLOSED) / GRIPPER_CLOSED)
        b.setJointMotorControlArray(self.robot, list(FINGER_JOINTS), pybullet.POSITION_CONTROL,
                                    targetPositions=[finger, finger], forces=[FINGER_FORCE, FINGER_FORCE])

    def _simulate(self, target_pos, target_quat, gripper) -> None:
        """One env step: 5 x (OSC update + stepSimulation) toward a fixed set-point."""
        for _ in range(FRAME_SKIP):
            self._control(target_pos, target_quat, gripper)
            self.bullet.stepSimulation()
        self._read_robot()

    def setpoint(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """The released P-law: one speed-capped P-step from the current pose toward the waypoint ``action``."""
        position = self.ee_pos + clip_norm(KP * (action[0:3] - self.ee_pos), MAX_SPEED) * DT
        rotation = clip_norm(KO * orientation_error(euler_to_quat(action[3:6]), self.ee_quat), MAX_ANGULAR_SPEED) * DT
        quat = quat_multiply(rotvec_to_quat(rotation), self.ee_quat)
        g = self.gripper_pos()
        gripper = float(np.clip(g + np.clip(KG * (action[6] - g), -MAX_GRIPPER_SPEED, MAX_GRIPPER_SPEED) * DT, 0, GRIPPER_CLOSED))
        return position, quat / np.linalg.norm(quat), gripper

    def _check_action(self, action) -> np.ndarray:
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape:
            raise ValueError(f"{type(self).__name__} expects an action of shape (7,) = {ACTION_NAMES}, got shape {action.shape}.")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"{type(self).__name__} action contains NaN or inf: {action}. Check the policy's output.")
        return action

    # --- Observation, contact, success ----------------------------------------------------
    def gripper_pos(self) -> float:
        """0 (open) .. 255 (closed) from the mean finger opening."""
        return float(GRIPPER_CLOSED * (1.0 - np.mean(self.q[7:9]) / FINGER_OPEN))

    def finger_contacts(self) -> tuple[bool, bool]:
        b = self.bullet
        return tuple(bool(b.getContactPoints(bodyA=self.robot, linkIndexA=link)) for link in FINGER_LINKS)

    def agent_state(self) -> np.ndarray:
        left, right = self.finger_contacts()
        return np.array(
            [*self.ee_pos, *ee_euler(self.ee_quat), *self.ee_vel, *self.ee_angvel, self.gripper_pos(), left, right],
            np.float32,
        )

    def object_state(self) -> np.ndarray:
        b = self.bullet
        pos, quat = b.getBasePositionAndOrientation(self.box)
        vel, angvel = b.getBaseVelocity(self.box)
        return np.array([*pos, *vel, *b.getEulerFromQuaternion(quat), *angvel, *self.box_size], np.float32)

    def _get_obs(self) -> dict[str, np.ndarray]:
        return {F.ENV_AGENT_POS: self.agent_state(), F.ENV_ENVIRONMENT_STATE: self.object_state(), F.ENV_GOAL: self.goal.copy()}

    def in_contact(self) -> bool:
        """Any contact between any robot link and the object (docs/reference.md, '3D contact')."""
        return bool(self.bullet.getContactPoints(bodyA=self.robot, bodyB=self.box))

    def _escaped(self, obs: dict[str, np.ndarray] | None = None) -> bool:
        """Physics blow-up: NaN/inf state, or the object fell off the table / left the walls."""
        obs = obs or self._get_obs()
        state = np.concatenate([obs[F.ENV_AGENT_POS], obs[F.ENV_ENVIRONMENT_STATE]])
        if not np.all(np.isfinite(state)):
            return True
        pos = obs[F.ENV_ENVIRONMENT_STATE][0:3]
        outside = np.any(np.abs(pos[0:2] - SURFACE_CENTER[0:2]) > SURFACE_BOUNDS / 2 + FALL_MARGIN)
        return bool(outside or pos[2] < TABLE_TOP_Z - FALL_MARGIN)

    def _get_info(self) -> dict:
        success = self.task_spec is not None and is_success(self.task_spec, self.object_state(), self.goal)
        return {F.INFO_CONTACT: self.in_contact(), F.INFO_IS_SUCCESS: success, F.INFO_BLOWUP: False}

    # --- Goal generation (task mode) -------------------------------------------------------
    def _make_task_episode(self) -> None:
        """Draw a start, make the goal with one scripted primitive, and restore the exact start."""
        primitives = self.primitive_library()
        for _ in range(GOAL_ATTEMPTS):
            self._draw_valid_start()
            saved = self.bullet.saveState()
            scene = primitives.Scene.from_obs(self._get_obs())
            choices = [c for c in primitives.feasible_choices(scene) if c.name in self.task_spec.primitive_names]
            if not choices:
                self.bullet.removeState(saved)
                continue
            choice = choices[self.np_random.integers(len(choices))]
            demo = self._run_primitive(primitives.make_primitive(scene, choice, self.np_random, single=True))
            escaped = self._escaped()
            goal = self.object_state()
            self.bullet.restoreState(saved)
            self.bullet.removeState(saved)
            self._read_robot()
            if not escaped and len(demo) and not is_success(self.task_spec, self.object_state(), goal):
                self.goal, self.goal_demo = goal, demo
                self.max_steps = len(demo) + EXTRA_EVAL_STEPS
                return
        raise RuntimeError(f"Could not make a non-trivial {self.task!r} goal in {GOAL_ATTEMPTS} starts.")

    def primitive_library(self):
        from plato_lerobot.play import block3d_primitives

        return block3d_primitives.library(self.PLATFORMS)

    def _run_primitive(self, primitive) -> np.ndarray:
        actions = []
        library = self.primitive_library()
        while (action := primitive.act(library.Scene.from_obs(self._get_obs()))) is not None:
            actions.append(action)
            self._simulate(*self.setpoint(np.asarray(action, np.float64)))
            if self._escaped():
                break
        return np.array(actions, np.float32).reshape(-1, len(ACTION_NAMES))

    # --- gymnasium API ---------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.steps = 0
        if self.task_spec is None:
            self._draw_valid_start()
            self.goal = np.zeros(len(ENVIRONMENT_STATE_NAMES), np.float32)
            self.goal_demo, self.max_steps = np.zeros((0, len(ACTION_NAMES)), np.float32), None
        else:
            self._make_task_episode()
        return self._get_obs(), self._get_info()

    def step(self, action):
        if self.robot is None:
            raise RuntimeError("Call reset() before step().")
        self._simulate(*self.setpoint(self._check_action(action)))
        self.steps += 1
        obs = self._get_obs()
        blowup = self._escaped(obs)
        if blowup:
            obs = {k: np.nan_to_num(v, nan=0.0, posinf=0.0, neginf=0.0) for k, v in obs.items()}
        success = not blowup and self.task_spec is not None and is_success(self.task_spec, obs[F.ENV_ENVIRONMENT_STATE], self.goal)
        info = {F.INFO_CONTACT: self.in_contact(), F.INFO_IS_SUCCESS: success, F.INFO_BLOWUP: blowup}
        truncated = blowup or (self.max_steps is not None and self.steps >= self.max_steps)
        return obs, 0.0, success, truncated, info

    # --- Rendering -------------------------------------------------------------------------
    def render(self):
        """The camera image (``rgb_array``); None in ``human`` mode (pybullet's window shows it) and without a mode.

        Before ``reset()`` (or after ``close()``) there is no simulation to look at: ``rgb_array``
        gets a black frame of the right shape, so callers can size video features up front
        (``plato-record --video``) without a hidden reset. ``gym.make`` keeps gymnasium's
        ``ResetNeeded`` rule on top.
        """
        if self.render_mode is None and not self.gui:  # gymnasium's convention; the robot has no visual meshes
            return None
        if self.bullet is None:
            return None if self.render_mode == "human" else np.zeros((self.render_size, self.render_size, 3), np.uint8)
        b = self.bullet
        view = b.computeViewMatrix([0.80, -0.22, 0.78], [0.40, 0.14, TABLE_TOP_Z], [0, 0, 1])
        projection = b.computeProjectionMatrixFOV(50.0, 1.0, 0.05, 3.0)
        renderer = pybullet.ER_BULLET_HARDWARE_OPENGL if self.gui else pybullet.ER_TINY_RENDERER
        _, _, rgba, _, _ = b.getCameraImage(self.render_size, self.render_size, view, projection, renderer=renderer)
        image = np.asarray(rgba, np.uint8).reshape(self.render_size, self.render_size, 4)[:, :, :3]
        return None if self.render_mode == "human" else np.ascontiguousarray(image)

    def close(self):
        if self.bullet is not None:
            try:
                self.bullet.disconnect()
            except pybullet.error:
                pass
            self.bullet._client = -1  # so BulletClient.__del__ does not disconnect again at shutdown
            self.bullet = None
        self.robot = self.box = None


_LIVE_ENVS: weakref.WeakSet[PandaTabletopEnv] = weakref.WeakSet()


@atexit.register
def _disconnect_before_shutdown() -> None:
    """Disconnect pybullet clients while ``os`` is still importable (BulletClient.__del__ needs it)."""
    for env in list(_LIVE_ENVS):
        env.close()
