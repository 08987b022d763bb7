"""What stands on the Panda worlds' table: one object per world, behind one small interface.

A world's object draws its start from the world's rng, builds its pybullet bodies, reports its
state vector (``environment_state``) and says what success compares. There is the box of the
Block3D worlds and the procedural mug of Mug3D-Platforms; a drawer and cabinet (Playroom3D) would
be one more class here with the same methods (docs/adding_a_world.md). Both objects start from an
:class:`ObjectStart` (position, yaw, size, mass) and share the state layout: position, velocity,
Euler, angular velocity, size (3 each).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet

from plato_lerobot.worlds.panda.geometry import euler_to_quat, quat_angle
from plato_lerobot.worlds.panda.scene import TABLE_TOP_Z
from plato_lerobot.worlds.tracking import TrackedPart, euler_matrices

# --- The box ('3D object and robot start') ------------------------------------------------
BOX_SIZE_RANGE = (0.025, 0.055)  # each side, m
BOX_MASS_RANGE = (0.05, 0.15)  # kg, randomised as the paper says
RELEASED_BOX_MASS = 0.1  # what the released code simulates (fixed_mass=True)
BOX_YAW_RANGE = (-np.pi / 4, np.pi / 4)
MAX_START_TILT = np.deg2rad(5.0)
BOX_COLOR = [0.85, 0.25, 0.2, 1]


@dataclass(frozen=True)
class ObjectStart:
    """An object start: position, yaw, size (box: side lengths; mug: its scale s three times), mass."""

    pos: tuple[float, float, float]
    yaw: float
    size: tuple[float, float, float]
    mass: float


BoxStart = ObjectStart  # the box's start (its first name)


class TabletopObject:
    """What the Panda worlds' objects share: the state vector and the success errors."""

    def __init__(self):
        self.bullet = None
        self.body: int | None = None
        self.size = np.zeros(3, np.float32)
        self.mass = 0.0

    def state(self) -> np.ndarray:
        """Position, velocity, Euler (pybullet roll-pitch-yaw), angular velocity, size: 15 entries."""
        b = self.bullet
        pos, quat = b.getBasePositionAndOrientation(self.body)
        vel, angvel = b.getBaseVelocity(self.body)
        return np.array([*pos, *vel, *b.getEulerFromQuaternion(quat), *angvel, *self.size], np.float32)

    @staticmethod
    def position(state: np.ndarray) -> np.ndarray:
        return state[0:3]

    @staticmethod
    def position_error(state: np.ndarray, goal: np.ndarray) -> float:
        return np.linalg.norm(state[0:3] - goal[0:3])

    @staticmethod
    def angle_error(state: np.ndarray, goal: np.ndarray) -> float:
        """Geodesic angle between the object's and the goal's orientations."""
        return quat_angle(euler_to_quat(state[6:9]), euler_to_quat(goal[6:9]))


class Box(TabletopObject):
    """A randomised box: side lengths, mass, yaw; ``environment_state`` is position, velocity, Euler, angular velocity, size."""

    @staticmethod
    def tracked_parts(states: np.ndarray) -> list[TrackedPart]:
        """The box as a tracker sees it, per frame of ``states`` (N, 15): its pose and sides."""
        return [TrackedPart(states[:, 0:3].astype(np.float64), euler_matrices(states[:, 6:9]), states[:, 12:15] / 2)]

    @staticmethod
    def draw_start(rng: np.random.Generator, low: np.ndarray, high: np.ndarray, fixed_mass: bool) -> BoxStart:
        """Sides, position in [low, high], yaw and mass, drawn in that order."""
        size = rng.uniform(*BOX_SIZE_RANGE, size=3)
        xy = rng.uniform(low, high)
        yaw = float(rng.uniform(*BOX_YAW_RANGE))
        mass = RELEASED_BOX_MASS if fixed_mass else float(rng.uniform(*BOX_MASS_RANGE))
        pos = (float(xy[0]), float(xy[1]), float(TABLE_TOP_Z + size[2] / 2 + 0.001))
        return ObjectStart(pos, yaw, tuple(float(s) for s in size), mass)

    def build(self, b, start: ObjectStart) -> int:
        self.bullet = b
        half = [s / 2 for s in start.size]
        collision = b.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
        visual = b.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=BOX_COLOR)
        orn = b.getQuaternionFromEuler([0.0, 0.0, start.yaw])
        self.body = b.createMultiBody(start.mass, collision, visual, list(start.pos), orn)
        self.size = np.asarray(start.size, np.float32)
        self.mass = start.mass
        return self.body

    @staticmethod
    def is_settled(state: np.ndarray) -> bool:
        """Upright (within 5 degrees) and resting on the surface: a valid start."""
        tilt = quat_angle(euler_to_quat(state[6:9]), euler_to_quat([0, 0, state[8]]))
        on_surface = abs(state[2] - (TABLE_TOP_Z + state[14] / 2)) < 0.005
        return tilt < MAX_START_TILT and on_surface


# --- The mug (docs/reference.md, 'Mug3D-Platforms') -----------------------------------------
# The released mug is pybullet_data's mug.urdf scaled by s; its collision mesh is not what this
# rebuild uses: the mug here is procedural, an open cylinder of box staves on a round bottom, with a
# rectangular loop handle on its local +y side. Every length below is a multiple of the scale s.
MUG_SCALE_RANGE = (0.05, 0.09)  # s, m
MUG_MASS_RANGE = (0.01, 0.05)  # kg, the released mug's configured range
RELEASED_MUG_MASS = 0.1  # what the released code simulates (fixed_mass=True)
MUG_FRICTION = 1.0  # the released mug URDF's lateral friction
MUG_YAW_RANGES = {
    "full": (-np.pi, np.pi),
    "subset": (-np.pi / 4, np.pi / 4),
}  # the paper's (S+) test / (S) training yaws
MUG_HEIGHT = 1.0  # x s
MUG_RADIUS = 0.30  # outer radius of the cup, x s (kept narrow so the Franka fingers clear it at the handle)
MUG_WALL = 0.05  # x s, at least MUG_MIN_WALL
MUG_MIN_WALL = 0.0025  # m
MUG_STAVES = 12  # boxes around the cup wall
HANDLE_THICKNESS = 0.12  # x s, along the mug's local x (what the fingers pinch)
HANDLE_REACH = 0.86  # x s: outer face of the handle along local +y
HANDLE_OUTER_BAR = 0.10  # x s, radial thickness of the handle's outer upright
HANDLE_TOP = (0.78, 0.90)  # x height: z range of the handle's top bar (the grasped part)
HANDLE_BOTTOM = (0.18, 0.30)  # x height: z range of the handle's bottom bar
MUG_GRASP_RADIUS = 0.6  # x s: the released handle grasp point along local +y
MUG_GRASP_ABOVE = (0.5, 0.02)  # grasp height above the mug's origin: s / 2 + 0.02 m (released)
MUG_COLOR = [0.25, 0.45, 0.85, 1]
MUG_UPRIGHT_ANGLE, MUG_UPRIGHT_AXIS = 0.1, 0.2  # released upright test: rotation angle, or its axis' xy-norm


def mug_parts(s: float) -> list[tuple[str, tuple, tuple, tuple]]:
    """The mug of scale ``s`` as (shape, size, position, quaternion) parts in its own frame.

    The frame's origin is the centre of the bottom (as the released asset's), z up, handle on +y.
    ``size`` is half extents for a box, (radius, length) for the bottom cylinder.
    """
    height, radius = MUG_HEIGHT * s, MUG_RADIUS * s
    wall = max(MUG_WALL * s, MUG_MIN_WALL)
    parts = [("cylinder", (radius, wall), (0.0, 0.0, wall / 2), (0.0, 0.0, 0.0, 1.0))]
    half_width = radius * np.tan(np.pi / MUG_STAVES)
    for k in range(MUG_STAVES):
        angle = 2 * np.pi * k / MUG_STAVES
        centre = (radius - wall / 2) * np.array([np.cos(angle), np.sin(angle)])
        quat = tuple(pybullet.getQuaternionFromEuler([0.0, 0.0, angle]))
        parts.append(("box", (wall / 2, half_width, (height - wall) / 2), (*centre, (height + wall) / 2), quat))
    t, reach, bar = HANDLE_THICKNESS * s / 2, HANDLE_REACH * s, HANDLE_OUTER_BAR * s
    inner = radius - wall / 2
    for low, high in (HANDLE_TOP, HANDLE_BOTTOM):
        parts.append(
            (
                "box",
                (t, (reach - inner) / 2, (high - low) * height / 2),
                (0.0, (reach + inner) / 2, (high + low) * height / 2),
                (0.0, 0.0, 0.0, 1.0),
            )
        )
    low, high = HANDLE_BOTTOM[0], HANDLE_TOP[1]
    parts.append(
        (
            "box",
            (t, bar / 2, (high - low) * height / 2),
            (0.0, reach - bar / 2, (high + low) * height / 2),
            (0.0, 0.0, 0.0, 1.0),
        )
    )
    return parts


def mug_handle_grasp(position: np.ndarray, yaw: float, s: float) -> np.ndarray:
    """The released handle grasp point: 0.6 s along the mug's local +y, s / 2 + 0.02 above its origin."""
    local_y = np.array([-np.sin(yaw), np.cos(yaw)])
    xy = np.asarray(position[:2]) + MUG_GRASP_RADIUS * s * local_y
    return np.array([*xy, position[2] + MUG_GRASP_ABOVE[0] * s + MUG_GRASP_ABOVE[1]])


def mug_is_upright(euler) -> bool:
    """The released test: the rotation from upright is small, or turns about a near-vertical axis."""
    quat = euler_to_quat(euler)
    angle = quat_angle(quat, [0.0, 0.0, 0.0, 1.0])
    sine = np.linalg.norm(quat[:3])
    axis_xy = np.linalg.norm(quat[:2]) / sine if sine > 1e-9 else 0.0
    return bool(angle < MUG_UPRIGHT_ANGLE or axis_xy < MUG_UPRIGHT_AXIS)


class Mug(TabletopObject):
    """A procedural mug of random scale s, mass and yaw; ``environment_state`` as the box's, size = (s, s, s) (released).

    ``yaw_range``: ``"full"`` (yaw in [-pi, pi), the paper's main table and its (S+) test) or
    ``"subset"`` (yaw in [-pi/4, pi/4], the paper's (S) training cut).
    """

    def __init__(self, yaw_range: str = "full"):
        super().__init__()
        if yaw_range not in MUG_YAW_RANGES:
            raise ValueError(f"yaw_range must be one of {sorted(MUG_YAW_RANGES)}, got {yaw_range!r}.")
        self.yaw_range = yaw_range

    def draw_start(self, rng: np.random.Generator, low: np.ndarray, high: np.ndarray, fixed_mass: bool) -> ObjectStart:
        """Scale, position in [low, high], yaw and mass, drawn in that order."""
        s = float(rng.uniform(*MUG_SCALE_RANGE))
        xy = rng.uniform(low, high)
        yaw = float(rng.uniform(*MUG_YAW_RANGES[self.yaw_range]))
        mass = RELEASED_MUG_MASS if fixed_mass else float(rng.uniform(*MUG_MASS_RANGE))
        return ObjectStart((float(xy[0]), float(xy[1]), float(TABLE_TOP_Z + 0.001)), yaw, (s, s, s), mass)

    @staticmethod
    def tracked_parts(states: np.ndarray) -> list[TrackedPart]:
        """The mug as a tracker sees it, per frame of ``states`` (N, 15): the cup's and the handle's bounding boxes."""
        s = states[:, 12:13].astype(np.float64)
        rotation = euler_matrices(states[:, 6:9])
        handle_y = ((MUG_RADIUS + HANDLE_REACH) / 2, (HANDLE_REACH - MUG_RADIUS) / 2)  # centre, half, x s
        handle_z = ((HANDLE_BOTTOM[0] + HANDLE_TOP[1]) / 2, (HANDLE_TOP[1] - HANDLE_BOTTOM[0]) / 2)  # x height
        boxes = (  # (centre, half) in the mug's frame, x s
            ((0.0, 0.0, MUG_HEIGHT / 2), (MUG_RADIUS, MUG_RADIUS, MUG_HEIGHT / 2)),
            (
                (0.0, handle_y[0], handle_z[0] * MUG_HEIGHT),
                (HANDLE_THICKNESS / 2, handle_y[1], handle_z[1] * MUG_HEIGHT),
            ),
        )
        return [
            TrackedPart(
                states[:, 0:3] + np.einsum("nij,nj->ni", rotation, s * np.array(centre)), rotation, s * np.array(half)
            )
            for centre, half in boxes
        ]

    def build(self, b, start: ObjectStart) -> int:
        self.bullet = b
        s = float(start.size[0])
        parts = mug_parts(s)
        kinds = [pybullet.GEOM_CYLINDER if kind == "cylinder" else pybullet.GEOM_BOX for kind, *_ in parts]
        extents = [list(size) if kind == "box" else [0.0, 0.0, 0.0] for kind, size, *_ in parts]
        radii = [size[0] if kind == "cylinder" else 0.0 for kind, size, *_ in parts]
        lengths = [size[1] if kind == "cylinder" else 0.0 for kind, size, *_ in parts]
        positions = [list(p) for *_, p, _ in parts]
        quats = [list(q) for *_, q in parts]
        collision = b.createCollisionShapeArray(
            kinds,
            radii=radii,
            halfExtents=extents,
            lengths=lengths,
            collisionFramePositions=positions,
            collisionFrameOrientations=quats,
        )
        visual = b.createVisualShapeArray(
            kinds,
            radii=radii,
            halfExtents=extents,
            lengths=lengths,
            rgbaColors=[MUG_COLOR] * len(parts),
            visualFramePositions=positions,
            visualFrameOrientations=quats,
        )
        orn = b.getQuaternionFromEuler([0.0, 0.0, start.yaw])
        self.body = b.createMultiBody(start.mass, collision, visual, list(start.pos), orn)
        b.changeDynamics(self.body, -1, lateralFriction=MUG_FRICTION)
        self.size = np.asarray(start.size, np.float32)
        self.mass = start.mass
        return self.body

    @staticmethod
    def is_settled(state: np.ndarray) -> bool:
        """Upright (within 5 degrees) and standing on the surface: a valid start."""
        tilt = quat_angle(euler_to_quat(state[6:9]), euler_to_quat([0, 0, state[8]]))
        return tilt < MAX_START_TILT and abs(state[2] - TABLE_TOP_Z) < 0.005
