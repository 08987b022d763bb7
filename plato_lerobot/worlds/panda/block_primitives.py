"""Scripted Block3D primitives: push (4 directions), top-rotate (+/-) and lift-place onto a platform.

Each primitive is a generator of *waypoint actions* ``(x, y, z, roll, pitch, yaw, gripper)``
that the world's P-law tracks (docs/reference.md, '3D primitive machinery', '3D block primitives', 'Waypoint
actions and the P-law'). All primitives run in the released *uniform-velocity mode* (what every paper
dataset used): each motion phase is a single waypoint, the phase's full displacement, held until
the end-effector is within tolerance of it or a step cap is reached. The world applies exactly the
learned policy's post-processing P-law to it, so a recorded waypoint is what a policy regresses
and replaying a recording reproduces it bit for bit.

A primitive is chosen as a :class:`Choice` (kind + direction of the object's motion);
:func:`feasible_choices` lists the ones the scene allows, :func:`make_primitive` draws the random
parameters and returns a :class:`Primitive` that is stepped with scenes. Each block world's
``primitives.py`` picks its kinds from these: Block3D-Flat plays push + top-rotate,
Block3D-Platforms push + lift (README evaluation flags).
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass

import numpy as np

from plato_lerobot.play.primitive import Primitive, Waypoints
from plato_lerobot.worlds.panda.geometry import euler_to_quat, quat_angle
from plato_lerobot.worlds.panda.robot import GRIPPER_CLOSED, ROBOT_BASE
from plato_lerobot.worlds.panda.scene import (
    DT,
    PLATFORM_TOP_Z,
    PLATFORM_WIDTH,
    SURFACE_BOUNDS,
    SURFACE_CENTER,
    TABLE_TOP_Z,
    WALL_THICKNESS,
)

PUSH, TOP_ROTATE, LIFT = "push", "top_rotate", "lift"
# Motion directions (the released motion names): forward = +y (toward the robot base), right = +x.
DIRECTIONS = {"forward": (0.0, 1.0), "left": (-1.0, 0.0), "backward": (0.0, -1.0), "right": (1.0, 0.0)}

TIMEOUT_STEPS = 120  # per-primitive cap set by the meta-policy
REACH_CAP = 40  # reach phase = timeout / 3
MOVE_CAP = 40  # one uniform-velocity waypoint
ROTATE_CAP = 25
RETREAT_CAP = 25
POSITION_TOLERANCE = 0.005  # m, "reached"
ANGLE_TOLERANCE = 0.05  # rad
VIA_TOLERANCE = 0.02  # m, intermediate frames above the object (our addition)
LIFT_TOLERANCE = 5 * POSITION_TOLERANCE
RELEASE_STEPS = 5  # wait_steps: gripper driven open
CLOSE_STEPS = 20  # gripper closing spread over at most 20 steps
RETREAT_STEPS = (5, 12)  # randint, at 0.2 m/s
RETREAT_SPEED = 0.2
MOTION_STEPS = (10, 25)  # randint n (random_motion)
MOTION_SPEED = (0.075, 0.15)  # U(v) m/s
PUSH_GRIPPER = 210.0
FINGERTIP_BELOW_EE = 0.0113  # Franka fingertips below panda_grasptarget (measured)
PUSH_EE_HEIGHT = 0.022  # ee above the object's bottom while pushing: fingertips ~1 cm above the support
GRASP_BELOW_TOP = 0.012  # ee below the object's top when grasping
GRASP_MIN_HEIGHT = 0.016  # ...but at least this above its bottom (fingertips clear the support)
APPROACH_HEIGHT = (0.10, 0.15)  # mid frame above the grasp / push point
WALL_CONTACT = 0.004  # m: an object face this close to an obstacle "touches" it
MIN_FREE_DISTANCE = 0.03  # m of free travel needed for a push / the goal to be non-trivial
YAW_REACH = 2.0  # rad: gripper yaws kept within this of -pi/2 (Franka joint-7 range)


@dataclass(frozen=True)
class Scene:
    """What a primitive looks at each step, parsed from a Block3D observation."""

    ee_pos: np.ndarray
    ee_euler: np.ndarray
    gripper: float
    finger_contacts: tuple[bool, bool]
    obj_pos: np.ndarray
    obj_euler: np.ndarray
    obj_size: np.ndarray
    PLATFORMS = False

    @classmethod
    def from_obs(cls, obs: dict) -> Scene:
        agent, obj = obs["agent_pos"].astype(np.float64), obs["environment_state"].astype(np.float64)
        return cls(
            agent[0:3], agent[3:6], float(agent[12]), (bool(agent[13]), bool(agent[14])), obj[0:3], obj[6:9], obj[12:15]
        )

    @property
    def rotation(self) -> np.ndarray:
        import pybullet

        return np.array(pybullet.getMatrixFromQuaternion(euler_to_quat(self.obj_euler))).reshape(3, 3)

    @property
    def extent(self) -> np.ndarray:
        """World axis-aligned extents of the (rotated) box."""
        return np.abs(self.rotation) @ self.obj_size

    @property
    def bottom(self) -> float:
        return float(self.obj_pos[2] - self.extent[2] / 2)

    @property
    def top(self) -> float:
        return float(self.obj_pos[2] + self.extent[2] / 2)

    @property
    def on_platform(self) -> bool:
        return self.PLATFORMS and self.bottom > TABLE_TOP_Z + 0.02


@dataclass(frozen=True)
class Choice:
    """A primitive kind moving the object in one direction; its name is the task label."""

    kind: str
    direction: str  # key of DIRECTIONS; for top-rotate "pos" (counter-clockwise from above) or "neg"

    @property
    def name(self) -> str:
        return f"rotate_{self.direction}" if self.kind == TOP_ROTATE else f"{self.kind}_{self.direction}"


# --- Geometry and feasibility -----------------------------------------------------------------


def obstacles(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Low and high xy limits the object can slide to: the walls, and the platforms for floor objects."""
    low = SURFACE_CENTER[:2] - SURFACE_BOUNDS / 2 + WALL_THICKNESS / 2
    high = SURFACE_CENTER[:2] + SURFACE_BOUNDS / 2 - WALL_THICKNESS / 2
    if scene.PLATFORMS and not scene.on_platform:
        low, high = low + PLATFORM_WIDTH, high - PLATFORM_WIDTH
    return low, high


def free_distance(scene: Scene, direction: str) -> float:
    """How far the object can move in ``direction`` before touching a wall (or platform side)."""
    d = np.array(DIRECTIONS[direction])
    low, high = obstacles(scene)
    half = scene.extent[:2] / 2
    axis = 0 if d[0] != 0 else 1
    if d[axis] > 0:
        return float(high[axis] - (scene.obj_pos[axis] + half[axis]))
    return float((scene.obj_pos[axis] - half[axis]) - low[axis])


def reach_yaw(ray_angle: float, yaw: float) -> float:
    """Shift a gripper yaw by pi (the hand is symmetric) to within +-90 degrees of the base ray."""
    yaw = (yaw - ray_angle + np.pi / 2) % np.pi + ray_angle - np.pi / 2
    return float(yaw)


def base_ray(scene: Scene) -> float:
    return float(np.arctan2(scene.obj_pos[1] - ROBOT_BASE[1], scene.obj_pos[0] - ROBOT_BASE[0]))


def grasp_yaws(scene: Scene) -> list[float]:
    """Gripper yaws closing the fingers along each of the box's two most horizontal axes."""
    rotation = scene.rotation
    axes = sorted(range(3), key=lambda i: abs(rotation[2, i]))[:2]
    yaws = []
    for i in axes:
        a = np.arctan2(rotation[1, i], rotation[0, i])
        # The Franka hand closes along its y axis, (sin yaw, -cos yaw) for a downward hand.
        yaws.append(reach_yaw(base_ray(scene), a + np.pi / 2))
    return yaws


def nearest_platform_point(scene: Scene, direction: str) -> np.ndarray:
    """The object's position projected onto the centre-line of the platform in ``direction``."""
    d = np.array(DIRECTIONS[direction])
    centre, half = SURFACE_CENTER[:2], SURFACE_BOUNDS / 2
    inner = half - WALL_THICKNESS / 2 - PLATFORM_WIDTH / 2  # platform centre-lines
    margin = PLATFORM_WIDTH + 0.03
    point = np.clip(scene.obj_pos[:2], centre - half + margin, centre + half - margin)
    axis = 0 if d[0] != 0 else 1
    point[axis] = centre[axis] + d[axis] * inner[axis]
    return point


def direction_name(vector: np.ndarray) -> str:
    """Released motion names: right (-45, 45], forward (45, 135], left |theta| > 135, backward (-135, -45] degrees."""
    theta = np.degrees(np.arctan2(vector[1], vector[0]))
    if -45 < theta <= 45:
        return "right"
    if 45 < theta <= 135:
        return "forward"
    if -135 < theta <= -45:
        return "backward"
    return "left"


def is_upright(scene: Scene) -> bool:
    return abs(scene.rotation[2, 2]) > np.cos(np.deg2rad(20))


def feasible_choices(scene: Scene) -> list[Choice]:
    choices = []
    if scene.bottom < TABLE_TOP_Z - 0.01:
        return choices
    for direction in DIRECTIONS:
        if free_distance(scene, direction) > MIN_FREE_DISTANCE:
            choices.append(Choice(PUSH, direction))
    if not is_upright(scene):
        return choices
    if scene.PLATFORMS:
        if scene.on_platform:
            choices.append(Choice(LIFT, direction_name(SURFACE_CENTER[:2] - scene.obj_pos[:2])))
        else:
            choices += [Choice(LIFT, direction) for direction in DIRECTIONS]
    else:
        choices += [Choice(TOP_ROTATE, "pos"), Choice(TOP_ROTATE, "neg")]
    return choices


# --- Running a primitive ---------------------------------------------------------------------


def waypoint(position, yaw: float, gripper: float) -> np.ndarray:
    """A downward-gripper waypoint (roll pi, pitch 0 on the world's Euler chart)."""
    return np.array([*position, np.pi, 0.0, yaw, gripper], np.float32)


def reached(scene: Scene, position, yaw: float, tolerance: float) -> bool:
    error = quat_angle(euler_to_quat(scene.ee_euler), euler_to_quat([np.pi, 0.0, yaw]))
    return np.linalg.norm(np.asarray(position) - scene.ee_pos) < tolerance and error < ANGLE_TOLERANCE


def go(scene: Scene, position, yaw: float, gripper: float, tolerance: float, cap: int, stop=None):
    """Hold one waypoint until the end-effector is within ``tolerance`` of it (or ``cap`` steps)."""
    for _ in range(cap):
        if reached(scene, position, yaw, tolerance) or (stop is not None and stop(scene)):
            break
        scene = yield waypoint(position, yaw, gripper)
    return scene


def hold(scene: Scene, position, yaw: float, gripper: float, steps: int, stop=None):
    for _ in range(steps):
        if stop is not None and stop(scene):
            break
        scene = yield waypoint(position, yaw, gripper)
    return scene


def approach(scene: Scene, position, yaw: float, gripper: float, rng) -> Generator[np.ndarray, Scene, Scene]:
    """Reach machinery: via a frame above ``position`` (turning there), then down to it (cap 40 in all)."""
    above = np.array([position[0], position[1], max(position[2], scene.top) + rng.uniform(*APPROACH_HEIGHT)])
    scene = yield from go(scene, above, yaw, gripper, VIA_TOLERANCE, REACH_CAP // 2)
    return (yield from go(scene, position, yaw, gripper, POSITION_TOLERANCE, REACH_CAP // 2))


def release_and_retreat(scene: Scene, yaw: float, retreat_dir: np.ndarray | None, distance: float):
    """Open the gripper over 5 steps in place, then (play only) one retreat waypoint."""
    here = scene.ee_pos.copy()
    scene = yield from hold(scene, here, yaw, 0.0, RELEASE_STEPS)
    if retreat_dir is not None and distance > 0:
        target = here + distance * retreat_dir / np.linalg.norm(retreat_dir)
        scene = yield from go(scene, target, yaw, 0.0, POSITION_TOLERANCE, RETREAT_CAP)
    return scene


def close_gripper(
    scene: Scene, position, yaw: float, closed: float = GRIPPER_CLOSED
) -> Generator[np.ndarray, Scene, Scene]:
    """Close to ``closed`` (255) over at most 20 steps or until both finger pads touch, then one more step."""
    scene = yield from hold(scene, position, yaw, closed, CLOSE_STEPS, stop=lambda s: all(s.finger_contacts))
    return (yield from hold(scene, position, yaw, closed, 2))


def push(scene: Scene, choice: Choice, rng, retreat_distance: float) -> Waypoints:
    d = np.array([*DIRECTIONS[choice.direction], 0.0])
    axis = 0 if d[0] != 0 else 1
    yaw = reach_yaw(base_ray(scene), 0.0 if axis == 0 else -np.pi / 2)
    start = scene.obj_pos - d * 1.3 * scene.extent[axis]
    start[2] = scene.bottom + PUSH_EE_HEIGHT
    scene = yield from approach(scene, start, yaw, PUSH_GRIPPER, rng)
    distance = rng.uniform(*MOTION_SPEED) * rng.integers(*MOTION_STEPS) * DT
    target = scene.ee_pos + d * distance
    target[2] = start[2]
    touching = lambda s: free_distance(s, choice.direction) < WALL_CONTACT  # noqa: E731
    scene = yield from go(scene, target, yaw, PUSH_GRIPPER, POSITION_TOLERANCE, MOVE_CAP, stop=touching)
    retreat = -d + np.array([0.0, 0.0, rng.uniform(0.06, 0.1)])
    yield from release_and_retreat(scene, yaw, retreat, retreat_distance)


def grasp(scene: Scene, rng) -> Generator[np.ndarray, Scene, tuple[Scene, np.ndarray, float]]:
    """Top grasp: open, approach from above at a grasp yaw, close. Returns the grasp pose."""
    yaws = grasp_yaws(scene)
    yaw = yaws[int(rng.integers(len(yaws)))]
    position = scene.obj_pos.copy()
    position[2] = max(scene.top - GRASP_BELOW_TOP, scene.bottom + GRASP_MIN_HEIGHT)
    scene = yield from approach(scene, position, yaw, 0.0, rng)
    scene = yield from close_gripper(scene, position, yaw)
    return scene, position, yaw


def top_rotate(scene: Scene, choice: Choice, rng, retreat_distance: float) -> Waypoints:
    scene, position, yaw = yield from grasp(scene, rng)
    omega = 7.5 * rng.uniform(*MOTION_SPEED) * (1.0 if choice.direction == "pos" else -1.0)
    angle = omega * rng.integers(*MOTION_STEPS) * DT
    final = float(np.clip(yaw + angle, -np.pi / 2 - YAW_REACH, -np.pi / 2 + YAW_REACH))
    scene = yield from go(scene, position, final, GRIPPER_CLOSED, POSITION_TOLERANCE, ROTATE_CAP)
    retreat = np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), 1.0])
    yield from release_and_retreat(scene, final, retreat, retreat_distance)


def lift(scene: Scene, choice: Choice, rng, retreat_distance: float) -> Waypoints:
    start_obj = scene.obj_pos.copy()
    if scene.on_platform:
        destination = SURFACE_CENTER[:2] + rng.uniform(-0.3, 0.3, size=2) * SURFACE_BOUNDS / 2
        support = TABLE_TOP_Z
    else:
        destination = nearest_platform_point(scene, choice.direction)
        support = PLATFORM_TOP_Z
    height = scene.extent[2]
    drop = np.array([*destination, support + height / 2 + rng.uniform(0.005, 0.015) + 0.025])
    via = np.array([*(start_obj[:2] + destination) / 2, PLATFORM_TOP_Z + height / 2 + rng.uniform(0.05, 0.1) + 0.1])
    scene, position, yaw = yield from grasp(scene, rng)
    offset = position - start_obj  # ee relative to the object while held
    scene = yield from go(scene, via + offset, yaw, GRIPPER_CLOSED, LIFT_TOLERANCE, MOVE_CAP)
    scene = yield from go(scene, drop + offset, yaw, GRIPPER_CLOSED, LIFT_TOLERANCE, MOVE_CAP)
    away = rng.uniform(-np.deg2rad(75), np.deg2rad(75))
    back = start_obj[:2] - destination
    back = back / max(np.linalg.norm(back), 1e-9)
    c, s = np.cos(away), np.sin(away)
    retreat = np.array([c * back[0] - s * back[1], s * back[0] + c * back[1], 1.0])
    yield from release_and_retreat(scene, yaw, retreat, retreat_distance)


def make_primitive(scene: Scene, choice: Choice, rng: np.random.Generator, single: bool = False) -> Primitive:
    """Draw the random parameters of ``choice`` and return the running primitive.

    ``single=True`` is the evaluation goal generator's ``--single_policy`` mode: no retreat.
    """
    retreat_distance = 0.0 if single else RETREAT_SPEED * int(rng.integers(*RETREAT_STEPS)) * DT
    if choice.kind == PUSH:
        steps = push(scene, choice, rng, retreat_distance)
    elif choice.kind == TOP_ROTATE:
        steps = top_rotate(scene, choice, rng, retreat_distance)
    else:
        steps = lift(scene, choice, rng, retreat_distance)
    return Primitive(choice, steps, TIMEOUT_STEPS)
