"""The Panda tabletop worlds: a Franka Panda, a procedural tabletop and one object, in pybullet.

Everything of the released ``BlockEnv3D`` / ``RobotBulletEnv`` that the block and mug worlds share
(docs/reference.md, '3D worlds'): the simulation parameters, the Panda (``pybullet_data/franka_panda/panda.urdf``
with the Franka hand; the authors' Robotiq variant is not public), the table slab and its four walls
(optionally the four platforms), one randomised object (a box, or the mug), the 50 Hz OSC torque controller, the
waypoint P-law, observations, contact, success and goal generation. The parts live in
``worlds/panda/``: the robot and its controller (``robot.py``), the tabletop (``scene.py``), the
object (``objects.py``) and rotation helpers (``geometry.py``); the gymnasium API, goal generation
and blow-up handling are the world base's (``worlds/base.py``). The worlds themselves
(``block3d_flat.py``, ``block3d_platforms.py``, ``mug3d_platforms.py``) name their tasks, whether they have
platforms and (the mug world) their object; ``playroom3d.py`` brings its own furniture through the same hooks.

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

import contextlib
from dataclasses import dataclass

import numpy as np
import pybullet
import pybullet_data
from gymnasium import spaces
from pybullet_utils import bullet_client

from plato_lerobot.worlds.base import PlayWorldEnv, Task
from plato_lerobot.worlds.panda.geometry import *  # noqa: F403  (importable from here too)
from plato_lerobot.worlds.panda.objects import *  # noqa: F403
from plato_lerobot.worlds.panda.objects import Box, ObjectStart, TabletopObject
from plato_lerobot.worlds.panda.robot import *  # noqa: F403
from plato_lerobot.worlds.panda.robot import FINGER_OPEN, GRIPPER_CLOSED, REST_Q, PandaRobot
from plato_lerobot.worlds.panda.scene import *  # noqa: F403
from plato_lerobot.worlds.panda.scene import (
    FRAME_SKIP,
    NUM_SUBSTEPS,
    SETTLE_SIM_STEPS,
    START_SETTLE_STEPS,
    SURFACE_CENTER,
    TABLE_TOP_Z,
    Tabletop,
    quiet_stdout,
    set_engine_parameters,
)
from plato_lerobot.worlds.registry import WORLDS
from plato_lerobot.worlds.tracking import GripperTrack, TrackingThresholds, euler_matrices, tracked_part_contact

# --- Evaluation ('Evaluation') ------------------------------------------------------------
POSITION_TOLERANCE = 0.025
ANGLE_TOLERANCE = np.deg2rad(15.0)
EXTRA_EVAL_STEPS = 50
GOAL_ATTEMPTS = 100
AT_REST_SPEED = 0.005  # m/s, object and end-effector: a settled scene reads < 1e-4 (task starts above it are redrawn)
AT_REST_SPIN = 0.05  # rad/s, object

_SPEC = WORLDS["block3d_flat"]  # both block worlds have the same robot, object and action layout
AGENT_POS_NAMES = list(_SPEC.agent_pos_names)
ENVIRONMENT_STATE_NAMES = list(_SPEC.environment_state_names)
ACTION_NAMES = list(_SPEC.action_names)


@dataclass(frozen=True)
class StartState:
    """Everything a reset draws; building the world from it reproduces the start exactly."""

    robot_q: tuple[float, ...]  # 7 arm joints (gripper open)
    object: ObjectStart  # what the world's object draws and builds from (Playroom3D: a PlayroomStart)


def push_tasks() -> dict[str, Task]:
    """The four push tasks both block worlds have (docs/reference.md, 'Evaluation tasks')."""
    return {
        f"push_{d}": Task((f"push_{d}",), "position", f"Push the block {d}.")
        for d in ("forward", "left", "backward", "right")
    }


def is_success(task: Task, object_state: np.ndarray, goal: np.ndarray) -> bool:
    """Object within 0.025 m of the goal position, or within 15 degrees of its orientation."""
    if task.criterion == "position":
        return bool(Box.position_error(object_state, goal) < POSITION_TOLERANCE)
    return Box.angle_error(object_state, goal) < ANGLE_TOLERANCE


class PandaTabletopEnv(PlayWorldEnv):
    """Base of the Panda tabletop worlds; subclasses set ``TASKS``, ``PLATFORMS`` and ``WORLD_NAME``.

    The world is a :class:`~plato_lerobot.worlds.panda.robot.PandaRobot` (``self.robot``), a
    :class:`~plato_lerobot.worlds.panda.scene.Tabletop` (``self.scene``) and one object
    (``self.object``, a :class:`~plato_lerobot.worlds.panda.objects.Box`). A world with another object or
    other furniture overrides the hooks below ``__init__`` (docs/adding_a_world.md, "A Panda world"):
    ``_make_object`` and ``_make_scene`` (Mug3D-Platforms, Playroom3D), ``_placeholder_start``,
    ``_connect_objects`` and ``_contact_bodies`` (Playroom3D).
    """

    AGENT_POS_NAMES, ENVIRONMENT_STATE_NAMES, ACTION_NAMES = AGENT_POS_NAMES, ENVIRONMENT_STATE_NAMES, ACTION_NAMES
    POSITION_TOLERANCE, ANGLE_TOLERANCE = POSITION_TOLERANCE, ANGLE_TOLERANCE
    EXTRA_EVAL_STEPS, GOAL_ATTEMPTS = EXTRA_EVAL_STEPS, GOAL_ATTEMPTS
    GOAL_DEMO_STOPS_ON_BLOWUP = True
    # plato-segment --from-motion (docs/segmentation.md, 'Without a contact sensor'): the hand pushes with its
    # fingers and knuckles up to ~3 cm from the grasp target, and an object that moves slower than 4 cm/s is
    # not being pushed; fingers that hold a part are within 4 mm of its width.
    TRACKING = TrackingThresholds(window=5, near=0.03, speed=0.04, grasp_gap=0.005, grasp_margin=0.004)
    TASKS: dict[str, Task] = {}
    PLATFORMS = False
    START_FRACTION: float | None = None  # central part of the surface the object starts in (None: the tabletop's)
    WORLD_NAME = "block3d"
    CAMERA_EYE, CAMERA_TARGET = (0.80, -0.22, 0.78), (0.40, 0.14, TABLE_TOP_Z)  # render()'s camera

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
        self._check_task_and_render_mode(task, render_mode)
        self.fixed_mass = fixed_mass
        self.randomize_robot_start = randomize_robot_start
        self.gui = gui or render_mode == "human"
        self.num_substeps = num_substeps  # released 40; fewer is faster but is not the released physics
        low = np.array([-1.0, -1.0, 0.0, -2 * np.pi, -2 * np.pi, -2 * np.pi, 0.0], np.float32)
        high = np.array([2.0, 2.0, 1.5, 2 * np.pi, 2 * np.pi, 2 * np.pi, GRIPPER_CLOSED], np.float32)
        self.action_space = spaces.Box(low, high, dtype=np.float32)
        self.bullet: bullet_client.BulletClient | None = None
        self.robot = PandaRobot()
        self.scene = self._make_scene()
        self.object = self._make_object()
        self.table: int | None = None
        self.walls: list[int] = []
        super().__init__(task, render_mode, render_size)

    # --- What stands on the table (the hooks a world with other objects or furniture overrides) ---
    # The object's bounding boxes as a tracker sees them (the class of what ``_make_object`` returns).
    tracked_parts = staticmethod(Box.tracked_parts)

    def _make_object(self) -> TabletopObject:
        """The world's object (called once, in ``__init__``)."""
        return Box()

    def _make_scene(self) -> Tabletop:
        """The furniture: anything with the Tabletop's ``build``, ``start_area`` and ``outside``."""
        return Tabletop(platforms=self.PLATFORMS, start_fraction=self.START_FRACTION)

    def _placeholder_start(self) -> StartState:
        """Any valid start: the world is built from it once, before the first IK robot start."""
        return StartState(tuple(REST_Q), ObjectStart((0.42, 0.13, 0.3), 0.0, (0.04, 0.04, 0.04), 0.1))

    def _connect_objects(self) -> None:
        """After the object is built: collision filters between it and the scene (none here)."""

    def _contact_bodies(self) -> list[int]:
        """The bodies whose contact with the robot is the interaction bit."""
        return [self.object.body]

    # --- The object (what tests and tools read) ----------------------------------------------

    @property
    def box(self) -> int | None:
        """pybullet id of the box (None before reset / after close)."""
        return self.object.body

    @property
    def box_size(self) -> np.ndarray:
        return self.object.size

    @property
    def box_mass(self) -> float:
        return self.object.mass

    # --- Physics setup -------------------------------------------------------------------
    def _connect(self) -> bullet_client.BulletClient:
        if self.bullet is None:
            with quiet_stdout():  # pybullet prints "argv[0]=" on every connection
                self.bullet = bullet_client.BulletClient(connection_mode=pybullet.GUI if self.gui else pybullet.DIRECT)
            self.bullet.setAdditionalSearchPath(pybullet_data.getDataPath())
            if self.gui:
                self.bullet.configureDebugVisualizer(pybullet.COV_ENABLE_GUI, 0)
                self.bullet.resetDebugVisualizerCamera(0.9, 180.0, -35.0, SURFACE_CENTER.tolist())
        return self.bullet

    def _build_world(self, start: StartState) -> None:
        """Reset the simulation, build everything from ``start`` and let it settle (deterministic)."""
        b = self._connect()
        if self.gui:
            b.configureDebugVisualizer(pybullet.COV_ENABLE_RENDERING, 0)
        b.resetSimulation()
        set_engine_parameters(b, self.num_substeps)
        self.table, self.walls = self.scene.build(b)
        self.robot.load(b, ignore_visual_shapes=self.render_mode is None and not self.gui)
        self.robot.pass_through(self.walls)
        self.robot.set_joints(start.robot_q)
        self.object.build(b, start.object)
        self._connect_objects()
        if self.gui:
            b.configureDebugVisualizer(pybullet.COV_ENABLE_RENDERING, 1)

        self.robot.read()
        hold = (self.robot.ee_pos.copy(), self.robot.ee_quat.copy(), 0.0)
        for _ in range(SETTLE_SIM_STEPS):
            self._control(*hold)
            b.stepSimulation()
        for _ in range(START_SETTLE_STEPS):
            self._simulate(*hold)

    def _start_box(self) -> tuple[np.ndarray, np.ndarray]:
        """Low and high xy corners of the object start box (docs/reference.md, '3D object and robot start')."""
        return self.scene.start_area()

    def _draw_start(self) -> StartState:
        rng = self.np_random
        low, high = self._start_box()
        drawn = self.object.draw_start(rng, low, high, self.fixed_mass)
        robot_q = tuple(REST_Q)
        if self.randomize_robot_start:
            robot_q = self._robot_start_q(rng.uniform(low, high))
        return StartState(robot_q, drawn)

    def _robot_start_q(self, xy: np.ndarray) -> tuple[float, ...]:
        """Released robot start: IK-place the gripper above ``xy`` at surface + 0.35 m, pointing down."""
        self._connect()
        if self.robot.body is None:
            self._build_world(self._placeholder_start())
        return self.robot.start_q(xy)

    def _start_is_valid(self) -> bool:
        """The settled object is upright, at rest on the surface, and the robot does not touch it."""
        return self.object.is_settled(self.object_state()) and not self.in_contact() and not self._escaped()

    def _at_rest(self) -> bool:
        """The object and the end-effector have stopped (an articulated scene's joints: its ``is_settled``)."""
        obj, agent = self.object_state(), self.agent_state()
        return bool(
            np.linalg.norm(obj[3:6]) < AT_REST_SPEED
            and np.linalg.norm(obj[9:12]) < AT_REST_SPIN
            and np.linalg.norm(agent[6:9]) < AT_REST_SPEED
        )

    # --- Control -----------------------------------------------------------------------------
    def _control(self, target_pos: np.ndarray, target_quat: np.ndarray, gripper: float) -> None:
        """One 50 Hz OSC torque update (``PandaRobot.control``)."""
        self.robot.control(target_pos, target_quat, gripper)

    def _simulate(self, target_pos, target_quat, gripper) -> None:
        """One env step: 5 x (OSC update + stepSimulation) toward a fixed set-point."""
        for _ in range(FRAME_SKIP):
            self._control(target_pos, target_quat, gripper)
            self.bullet.stepSimulation()
        self.robot.read()

    def setpoint(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """The released P-law (``PandaRobot.setpoint``)."""
        return self.robot.setpoint(action)

    def _apply_action(self, action: np.ndarray) -> None:
        self._simulate(*self.setpoint(np.asarray(action, np.float64)))

    def still_action(self) -> np.ndarray:
        """Doing nothing: a waypoint at the end-effector's own pose and gripper opening."""
        agent = self.agent_state()
        return np.array([*agent[0:6], agent[12]], np.float32)

    # --- Observation, contact, success ----------------------------------------------------
    def gripper_pos(self) -> float:
        return self.robot.gripper_pos()

    def agent_state(self) -> np.ndarray:
        return self.robot.state()

    def object_state(self) -> np.ndarray:
        return self.object.state()

    def in_contact(self) -> bool:
        """Any contact between any robot link and the object, or the bodies ``_contact_bodies`` names (docs/reference.md, '3D contact')."""
        return any(self.bullet.getContactPoints(bodyA=self.robot.body, bodyB=body) for body in self._contact_bodies())

    @classmethod
    def tracked_contact(
        cls, agent_state: np.ndarray, object_state: np.ndarray, actions: np.ndarray, offsets: np.ndarray, fps: float
    ) -> np.ndarray:
        """Contact without the sensor: the hand grasps a tracked part, pushes one that moves, or presses on
        furniture that does not give (``worlds/tracking.py``). The finger contact entries of the state are not read."""
        agent = agent_state.astype(np.float64)
        robot = GripperTrack(
            tool=agent[:, 0:3],  # the grasp target, between the finger pads
            finger_axis=euler_matrices(agent[:, 3:6])[:, :, 1],  # the Franka fingers close along the hand's y
            opening=2 * FINGER_OPEN * (1.0 - agent[:, 12] / GRIPPER_CLOSED),
            command=np.asarray(actions, np.float64)[:, 0:3],
            velocity=agent[:, 6:9],
        )
        return tracked_part_contact(robot, cls.tracked_parts(object_state), offsets, fps, cls.TRACKING)

    def _outside(self, obs: dict[str, np.ndarray]) -> bool:
        """Blow-up (besides NaN/inf, see the base): the object fell off the table or left the walls."""
        return self.scene.outside(self.object.position(obs["environment_state"]))

    def position_error(self, object_state: np.ndarray, goal: np.ndarray) -> float:
        return self.object.position_error(object_state, goal)

    def angle_error(self, object_state: np.ndarray, goal: np.ndarray) -> float:
        return self.object.angle_error(object_state, goal)

    # --- Goal generation: pybullet's saveState / restoreState put the exact start back --------
    def _snapshot(self, start):
        return self.bullet.saveState()

    def _restore(self, snapshot) -> None:
        self.bullet.restoreState(snapshot)
        self.bullet.removeState(snapshot)
        self.robot.read()

    def _discard(self, snapshot) -> None:
        self.bullet.removeState(snapshot)

    def _is_built(self) -> bool:
        return self.robot.body is not None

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
        view = b.computeViewMatrix(list(self.CAMERA_EYE), list(self.CAMERA_TARGET), [0, 0, 1])
        projection = b.computeProjectionMatrixFOV(50.0, 1.0, 0.05, 3.0)
        renderer = pybullet.ER_BULLET_HARDWARE_OPENGL if self.gui else pybullet.ER_TINY_RENDERER
        _, _, rgba, _, _ = b.getCameraImage(self.render_size, self.render_size, view, projection, renderer=renderer)
        image = np.asarray(rgba, np.uint8).reshape(self.render_size, self.render_size, 4)[:, :, :3]
        return None if self.render_mode == "human" else np.ascontiguousarray(image)

    def _release_world(self) -> None:
        """Disconnect the pybullet client (also at interpreter exit: ``BulletClient.__del__`` needs ``os``)."""
        if self.bullet is not None:
            with contextlib.suppress(pybullet.error):
                self.bullet.disconnect()
            self.bullet._client = -1  # so BulletClient.__del__ does not disconnect again at shutdown
            self.bullet = None
        self.robot.body = self.object.body = None
