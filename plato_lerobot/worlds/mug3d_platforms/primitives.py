"""Scripted Mug3D-Platforms primitives: handle-grasp drag (4 directions), rotate about the mug (+/-), lift onto a platform.

The released mug primitives (docs/reference.md, 'Mug3D-Platforms primitives') on the Block3D
machinery of :mod:`plato_lerobot.worlds.panda.block_primitives` (uniform-velocity waypoints, the P-law,
reach, close, release and retreat, motion names): every mug primitive starts with the released
handle grasp, the gripper tip at the mug's origin + 0.6 s along its local +y (the handle) and
s / 2 + 0.02 m above it, the hand's long axis along the handle so the fingers pinch it.

- **Drag** (``pull_*``, the paper's Push-F/L/B/R; released ``mug_grasp_move``): pre-grasp opening
  U(100, 200), close to 250, move one of the 4 world directions (drawn with the released centre
  bias) with an upward slope of 0.02, displacement v x n x 0.1 s, release, retreat straight up.
- **Rotate** (``rotate_pos`` / ``rotate_neg``, released ``top_rot_*``): handle grasp, then the gripper
  swings on the circle of the handle radius around the mug's axis while turning with it, at
  7.5 v rad/s for n steps, the angle limited by the hand's yaw range.
- **Lift** (``lift_*``): handle grasp (opening 0, close to 250), carry through a via point
  U(0.08, 0.13) m above the platform height to a point of the platform in that direction where the
  mug's cup and handle fit (or, from a platform, back to the table), set it 0.01-0.02 m above its
  support, release, retreat up.

Meta-policy (released ``--no_push --do_lift --use_rotate --more_lift``): kinds weighted drag 2,
rotate 1, lift 1.5; nothing is feasible (the episode ends) when the mug is not upright, or is on a
platform but not over a platform strip.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plato_lerobot.play.primitive import Primitive, Waypoints
from plato_lerobot.worlds.panda import block_primitives as b3d
from plato_lerobot.worlds.panda.block_primitives import (  # noqa: F401  (the shared machinery, importable from here)
    ANGLE_TOLERANCE,
    DIRECTIONS,
    LIFT_TOLERANCE,
    MIN_FREE_DISTANCE,
    MOTION_SPEED,
    MOTION_STEPS,
    MOVE_CAP,
    POSITION_TOLERANCE,
    RETREAT_SPEED,
    RETREAT_STEPS,
    ROTATE_CAP,
    TIMEOUT_STEPS,
    VIA_TOLERANCE,
    WALL_CONTACT,
    Choice,
    base_ray,
    direction_name,
    free_distance,
    go,
    reach_yaw,
    release_and_retreat,
)
from plato_lerobot.worlds.panda.objects import (
    HANDLE_REACH,
    MUG_HEIGHT,
    MUG_RADIUS,
    mug_handle_grasp,
    mug_is_upright,
)
from plato_lerobot.worlds.panda.scene import (
    DT,
    PLATFORM_TOP_Z,
    PLATFORM_WIDTH,
    SURFACE_BOUNDS,
    SURFACE_CENTER,
    TABLE_TOP_Z,
    WALL_THICKNESS,
)

PULL, ROTATE, LIFT = "pull", "top_rotate", "lift"
KINDS = (PULL, ROTATE, LIFT)
KIND_WEIGHTS = {PULL: 2.0, ROTATE: 1.0, LIFT: 1.5}  # released weights (lift 1.5 with --more_lift)
MUG_CLOSED = 250.0  # released closing target on the handle
PULL_OPENING = (100.0, 200.0)  # released pre-grasp opening of the drag (and, here, of the rotate)
PULL_SLOPE = 0.02  # released upward component of the drag direction (unnormalised)
ROTATE_SPEED = 7.5  # rad/s per m/s of the drawn speed, as the block's top-rotate
ARC_STEP = 0.25  # rad between the waypoints of the rotation arc
ARC_CAP = 8  # steps per intermediate arc waypoint
VIA_ABOVE = (0.08, 0.13)  # released via-point height above the platform (plus half the mug's height)
DROP_ABOVE = (0.01, 0.02)  # released: the mug set down this far above its support
LIFT_RETREAT_UP = 3.0  # released retreat z weight (uniform mode)
PLATFORM_FIT_MARGIN = 0.005  # m between the mug (cup or handle) and the wall behind the platform
PLATFORM_SUPPORT = 1.2  # x cup radius: the origin this far inside the platform edge (the whole bottom on it)
ON_PLATFORM_STRIP = 0.005  # m: a mug on a platform must have its origin over a platform strip (plus this)


@dataclass(frozen=True)
class MugScene(b3d.Scene):
    """A Mug3D observation: the object is the mug, ``obj_size`` its scale s three times, ``obj_pos`` its bottom's centre."""

    PLATFORMS = True

    @property
    def scale(self) -> float:
        return float(self.obj_size[0])

    @property
    def height(self) -> float:
        return MUG_HEIGHT * self.scale

    @property
    def radius(self) -> float:
        return MUG_RADIUS * self.scale

    @property
    def reach(self) -> float:
        """Distance from the mug's axis to the outer face of its handle."""
        return HANDLE_REACH * self.scale

    @property
    def extent(self) -> np.ndarray:
        """World extents of the circle the handle sweeps (a conservative footprint), and the height."""
        return np.array([2 * self.reach, 2 * self.reach, self.height])

    @property
    def bottom(self) -> float:
        return float(self.obj_pos[2])

    @property
    def top(self) -> float:
        return self.bottom + self.height

    @property
    def yaw(self) -> float:
        return float(self.obj_euler[2])

    @property
    def upright(self) -> bool:
        return mug_is_upright(self.obj_euler)

    @property
    def handle(self) -> np.ndarray:
        """World xy vector from the mug's axis to the outer face of its handle."""
        return self.reach * np.array([-np.sin(self.yaw), np.cos(self.yaw)])


Scene = MugScene


# --- Geometry and feasibility -----------------------------------------------------------------


def wall_faces() -> tuple[np.ndarray, np.ndarray]:
    """Low and high xy of the walls' inner faces."""
    half = SURFACE_BOUNDS / 2 - WALL_THICKNESS / 2
    return SURFACE_CENTER[:2] - half, SURFACE_CENTER[:2] + half


def over_platform_strip(scene: MugScene) -> bool:
    """The mug's origin lies over one of the four platforms."""
    low, high = wall_faces()
    inset = PLATFORM_WIDTH - ON_PLATFORM_STRIP
    xy = scene.obj_pos[:2]
    return bool(np.any(xy < low + inset) or np.any(xy > high - inset))


def platform_fit(scene: MugScene, direction: str) -> tuple[float, float]:
    """Range of the mug origin's distance from the wall in ``direction`` where it stands on that platform.

    Its cup and handle keep clear of the wall, and the origin is at least 1.2 cup radii inside the
    platform's edge. Empty (low > high) when the handle points too much toward the wall.
    """
    d = np.array(DIRECTIONS[direction])
    toward_wall = float(np.dot(scene.handle, d))
    low = max(scene.radius, toward_wall) + PLATFORM_FIT_MARGIN
    high = PLATFORM_WIDTH - PLATFORM_SUPPORT * scene.radius
    return low, high


def platform_destination(scene: MugScene, direction: str, rng: np.random.Generator) -> np.ndarray:
    """A point of the platform in ``direction`` where the mug fits: the mug's position projected on it."""
    d = np.array(DIRECTIONS[direction])
    axis = 0 if d[0] != 0 else 1
    low, high = wall_faces()
    margin = scene.reach + PLATFORM_FIT_MARGIN  # from the perpendicular walls
    point = np.clip(scene.obj_pos[:2], low + margin, high + 0 - margin)
    fit_low, fit_high = platform_fit(scene, direction)
    inset = rng.uniform(fit_low, fit_high)
    wall = high[axis] if d[axis] > 0 else low[axis]
    point[axis] = wall - d[axis] * inset
    return point


def rotation_is_clear(scene: MugScene) -> bool:
    """The circle the handle sweeps keeps clear of the walls and platforms."""
    return all(free_distance(scene, direction) > WALL_CONTACT for direction in DIRECTIONS)


def feasible_choices(scene: MugScene) -> list[Choice]:
    """Released rules: nothing when the mug is down or fell, or is on a platform but not over a platform strip."""
    if not scene.upright or scene.bottom < TABLE_TOP_Z - 0.01:
        return []
    if scene.on_platform:
        if not over_platform_strip(scene):
            return []
        return [Choice(LIFT, direction_name(SURFACE_CENTER[:2] - scene.obj_pos[:2]))]
    choices = [Choice(PULL, d) for d in DIRECTIONS if free_distance(scene, d) > MIN_FREE_DISTANCE]
    if rotation_is_clear(scene):
        choices += [Choice(ROTATE, "pos"), Choice(ROTATE, "neg")]
    for direction in DIRECTIONS:
        low, high = platform_fit(scene, direction)
        if low <= high:
            choices.append(Choice(LIFT, direction))
    return choices


def draw_choice(
    scene: MugScene, choices: list[Choice], rng: np.random.Generator, previous: Choice | None = None
) -> Choice:
    """The released meta-policy: a kind by its weight, then a drag direction biased toward the table's centre
    (the previous choice plays no part here)."""
    kinds = [kind for kind in KINDS if any(c.kind == kind for c in choices)]
    weights = np.array([KIND_WEIGHTS[kind] for kind in kinds])
    kind = kinds[rng.choice(len(kinds), p=weights / weights.sum())]
    sides = [c for c in choices if c.kind == kind]
    if kind != PULL:
        return sides[rng.integers(len(sides))]
    to_centre = SURFACE_CENTER[:2] - scene.obj_pos[:2]
    centre_angle = np.arctan2(to_centre[1], to_centre[0])
    angles = [
        np.abs((np.arctan2(*DIRECTIONS[c.direction][::-1]) - centre_angle + np.pi) % (2 * np.pi) - np.pi) for c in sides
    ]
    p = np.pi - np.array(angles) + 0.05
    return sides[rng.choice(len(sides), p=p / p.sum())]


# --- Running a primitive ---------------------------------------------------------------------


def handle_grasp(scene: MugScene, rng, opening: float):
    """Open to ``opening``, approach the handle from above with the hand along it, close to 250."""
    position = mug_handle_grasp(scene.obj_pos, scene.yaw, scene.scale)
    yaw = reach_yaw(base_ray(scene), scene.yaw + np.pi / 2)  # the hand's long axis along the handle
    scene = yield from b3d.approach(scene, position, yaw, opening, rng)
    scene = yield from b3d.close_gripper(scene, position, yaw, MUG_CLOSED)
    return scene, position, yaw


def motion_distance(rng) -> float:
    return float(rng.uniform(*MOTION_SPEED) * rng.integers(*MOTION_STEPS) * DT)


def drag(scene: MugScene, choice: Choice, rng, retreat_distance: float) -> Waypoints:
    opening = rng.uniform(*PULL_OPENING)
    distance = motion_distance(rng)
    scene, _, yaw = yield from handle_grasp(scene, rng, opening)
    distance = min(distance, max(free_distance(scene, choice.direction) - WALL_CONTACT, 0.0))
    target = scene.ee_pos + distance * np.array([*DIRECTIONS[choice.direction], PULL_SLOPE])
    touching = lambda s: free_distance(s, choice.direction) < WALL_CONTACT  # noqa: E731
    scene = yield from go(scene, target, yaw, MUG_CLOSED, POSITION_TOLERANCE, MOVE_CAP, stop=touching)
    yield from release_and_retreat(scene, yaw, np.array([0.0, 0.0, 1.0]), retreat_distance)


def rotate(scene: MugScene, choice: Choice, rng, retreat_distance: float) -> Waypoints:
    opening = rng.uniform(*PULL_OPENING)
    omega = ROTATE_SPEED * rng.uniform(*MOTION_SPEED) * (1.0 if choice.direction == "pos" else -1.0)
    angle = omega * rng.integers(*MOTION_STEPS) * DT
    axis = scene.obj_pos.copy()
    scene, position, yaw = yield from handle_grasp(scene, rng, opening)
    final = float(np.clip(yaw + angle, -np.pi / 2 - b3d.YAW_REACH, -np.pi / 2 + b3d.YAW_REACH))
    angle = final - yaw
    arm = position[:2] - axis[:2]
    steps = max(1, int(np.ceil(abs(angle) / ARC_STEP)))
    for k in range(1, steps + 1):
        theta = angle * k / steps
        c, s = np.cos(theta), np.sin(theta)
        point = np.array([axis[0] + c * arm[0] - s * arm[1], axis[1] + s * arm[0] + c * arm[1], position[2]])
        last = k == steps
        scene = yield from go(
            scene,
            point,
            yaw + theta,
            MUG_CLOSED,
            POSITION_TOLERANCE if last else VIA_TOLERANCE,
            ROTATE_CAP if last else ARC_CAP,
        )
    retreat = np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), 1.0])
    yield from release_and_retreat(scene, final, retreat, retreat_distance)


def lift(scene: MugScene, choice: Choice, rng, retreat_distance: float) -> Waypoints:
    start = scene.obj_pos.copy()
    if scene.on_platform:
        destination = SURFACE_CENTER[:2] + rng.uniform(-0.3, 0.3, size=2) * SURFACE_BOUNDS / 2
        support = TABLE_TOP_Z
    else:
        destination = platform_destination(scene, choice.direction, rng)
        support = PLATFORM_TOP_Z
    drop = np.array([*destination, support + rng.uniform(*DROP_ABOVE)])
    via = np.array([*(start[:2] + destination) / 2, PLATFORM_TOP_Z + scene.height / 2 + rng.uniform(*VIA_ABOVE)])
    scene, position, yaw = yield from handle_grasp(scene, rng, 0.0)
    offset = position - start  # the gripper relative to the mug's origin while it holds the handle
    scene = yield from go(scene, via + offset, yaw, MUG_CLOSED, LIFT_TOLERANCE, MOVE_CAP)
    scene = yield from go(scene, drop + offset, yaw, MUG_CLOSED, POSITION_TOLERANCE, MOVE_CAP)
    away = rng.uniform(-np.deg2rad(75), np.deg2rad(75))
    back = start[:2] - destination
    back = back / max(np.linalg.norm(back), 1e-9)
    c, s = np.cos(away), np.sin(away)
    retreat = np.array([c * back[0] - s * back[1], s * back[0] + c * back[1], LIFT_RETREAT_UP])
    yield from release_and_retreat(scene, yaw, retreat, retreat_distance)


PRIMITIVES = {PULL: drag, ROTATE: rotate, LIFT: lift}


def make_primitive(scene: MugScene, choice: Choice, rng: np.random.Generator, single: bool = False) -> Primitive:
    """Draw the random parameters of ``choice`` and return the running primitive (``single``: no retreat)."""
    retreat_distance = 0.0 if single else RETREAT_SPEED * int(rng.integers(*RETREAT_STEPS)) * DT
    return Primitive(choice, PRIMITIVES[choice.kind](scene, choice, rng, retreat_distance), TIMEOUT_STEPS)
