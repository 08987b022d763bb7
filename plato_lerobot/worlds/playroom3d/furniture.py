"""The Playroom3D furniture, built from pybullet primitives: a desk, a drawer (prismatic) and a cabinet (hinged door).

The released playroom loads custom meshes that are not public; this is our procedural rebuild
with the released joint conventions and the released cabinet interior (docs/reference.md,
'Playroom3D'). Everything the primitives need to know about the furniture is here, so they import
this module and never the env.

Frame: the robot base is at (0.4, 0.5, 0) and faces -y. The desk top (z = 0.285 m, as the Block3D
table) spans x in [0.12, 0.72], y in [-0.30, 0.10]; the cabinet stands on its back right, the
drawer slides out of its front edge toward the robot (+y).

- Drawer: one link on a prismatic joint, ``q`` = 0 fully out (open) .. 0.194 m fully in (closed),
  normalised ``1 - q / 0.194`` (1 open, 0 closed). A handle post sticks 6 cm out of its front.
- Cabinet: a static shell (back, sides, top) around the released interior box, and a door on a
  revolute hinge: ``q`` = 0 open (door perpendicular to the cabinet front, pointing at the robot)
  .. pi/2 - 0.1 closed, normalised ``1 - q / (pi/2)``. A handle post sticks 6 cm out of the door.
- The robot passes through the cabinet shell (as it passes through the Block3D walls); the block
  does not. The drawer and the door do not collide with the desk, the shell or each other.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pybullet

from plato_lerobot.worlds.panda.geometry import euler_to_quat, quat_angle
from plato_lerobot.worlds.panda.objects import MAX_START_TILT, Box, BoxStart
from plato_lerobot.worlds.panda.scene import TABLE_TOP_Z, static_box
from plato_lerobot.worlds.tracking import TrackedPart, TrackingThresholds, yaw_matrices

# --- Desk ('Playroom3D': our procedural desk) ----------------------------------------------
DESK_TOP_Z = TABLE_TOP_Z
DESK_X = (0.12, 0.72)
DESK_Y = (-0.30, 0.10)  # the front edge (+y) faces the robot
DESK_THICKNESS = 0.03
DESK_COLOR = [0.62, 0.47, 0.33, 1]
# The desk and the cabinet shell keep pybullet's default contact, not the block worlds' released soft
# one (``static_box``): on that, a block resting on the desk fell through it while the hand pressed
# the cabinet door (docs/notes.md, "Blocks through the desk").
RELEASED_SURFACE_CONTACT = False
LEG_SIZE = 0.04

# --- Cabinet: the released interior box, our shell and door ---------------------------------
CABINET_INTERIOR_CENTER = np.array([0.48, -0.17])  # released 'shelf' centre (x, y) on the desk
CABINET_INTERIOR_SIZE = np.array([0.33, 0.11])  # released extents (x, y)
CABINET_HEIGHT = 0.20  # interior height = door height (released door 0.30 x 0.20)
SHELL_THICKNESS = 0.01
CABINET_FRONT_Y = CABINET_INTERIOR_CENTER[1] + CABINET_INTERIOR_SIZE[1] / 2  # -0.115
DOOR_WIDTH = 0.33  # covers the whole interior front (ours; the released door is 0.30 wide)
DOOR_THICKNESS = 0.02
DOOR_GAP = 0.002  # door bottom above the desk
HINGE = np.array(
    [
        CABINET_INTERIOR_CENTER[0] + CABINET_INTERIOR_SIZE[0] / 2 + SHELL_THICKNESS,
        CABINET_FRONT_Y + DOOR_THICKNESS / 2,
        DESK_TOP_Z + DOOR_GAP,
    ]
)
CABINET_OPEN_Q, CABINET_CLOSED_Q = 0.0, np.pi / 2 - 0.1  # released joint values
CABINET_OPEN_THRESHOLD = 0.75  # normalised: 'cabinet open' pre-condition of the primitives
DOOR_MASS = 0.5
# Joint friction: a velocity motor with zero target. pybullet turns its force into an impulse with the
# full 0.02 s step and applies it in each of the 40 substeps, so the effective limit is 40x the value
# (measured): the released door's 0.005 resists about 0.2 N m.
DOOR_FRICTION_TORQUE = 0.005  # the released value
HANDLE_PROTRUSION, HANDLE_WIDTH, HANDLE_HEIGHT = 0.07, 0.02, 0.04
HANDLE_GRASP = 0.05  # grasp point from the door / drawer face: the Franka hand (0.071 m deep) clears the face
DOOR_HANDLE_FROM_EDGE = 0.045  # handle centre from the door's free edge
HANDLE_FRICTION = 1.0

# --- Drawer ----------------------------------------------------------------------------------
DRAWER_TRAVEL = 0.194  # released prismatic travel, m
DRAWER_OPEN_Q, DRAWER_CLOSED_Q = 0.0, DRAWER_TRAVEL
DRAWER_OPEN_THRESHOLD = 0.5  # normalised: 'drawer open' pre-condition
DRAWER_X = 0.26  # centre of the drawer in x
DRAWER_WIDTH, DRAWER_DEPTH = 0.24, 0.22  # outer x, y
DRAWER_WALL = 0.01
DRAWER_SIDE_HEIGHT, DRAWER_FRONT_HEIGHT = 0.06, 0.07
DRAWER_BOTTOM_Z = 0.18  # under the desk top (its underside is at 0.255)
DRAWER_FLOOR_Z = DRAWER_BOTTOM_Z + DRAWER_WALL  # a block in the drawer rests here
DRAWER_CLOSED_FRONT_Y = DESK_Y[1] + 0.01  # outer face of the front panel when closed
DRAWER_HANDLE_Z = DRAWER_BOTTOM_Z + 0.052  # handle centre height (world)
DRAWER_MASS = 0.5
DRAWER_FRICTION_FORCE = 0.05  # about 2 N effective (see DOOR_FRICTION_TORQUE)
DRAWER_COLOR, CABINET_COLOR, HANDLE_COLOR = [0.35, 0.55, 0.75, 1], [0.55, 0.6, 0.55, 1], [0.2, 0.2, 0.2, 1]

# --- Block: released start box as fractions of the free surface's half-extents --------------
SURFACE_X = DESK_X
SURFACE_Y = (CABINET_FRONT_Y, DESK_Y[1])  # the free desk top in front of the cabinet
SURFACE_CENTER = np.array([np.mean(SURFACE_X), np.mean(SURFACE_Y), DESK_TOP_Z])
SURFACE_BOUNDS = np.array([SURFACE_X[1] - SURFACE_X[0], SURFACE_Y[1] - SURFACE_Y[0]])
START_FRACTION_LOW, START_FRACTION_HIGH = np.array([-0.6, -0.2]), np.array([0.0, 0.8])
# plato-segment --from-motion (worlds/tracking.py): the furniture's joint positions are exact (no smoothing); a
# hand that presses on a drawer or a door which does not give touches it (a drawer held at its stop).
FURNITURE_TRACKING = TrackingThresholds(
    window=1,
    near=0.03,
    speed=0.04,
    grasp_gap=0.005,
    grasp_margin=0.004,
    held_near=0.06,
    held_error=0.02,
    held_speed=0.05,
)
CARRY_SUBSTEPS = 20  # released: drawer contact this long (0.4 s) without the robot glues the block to the drawer
FALL_MARGIN = 0.05

# Indices of the furniture joints in environment_state (after the block's 15 entries).
DRAWER_Q, DRAWER_QD, CABINET_Q, CABINET_QD = 15, 16, 17, 18


def start_area() -> tuple[np.ndarray, np.ndarray]:
    """Low and high xy corners of the block's start box (released fractions of the free surface)."""
    half = SURFACE_BOUNDS / 2
    return SURFACE_CENTER[:2] + START_FRACTION_LOW * half, SURFACE_CENTER[:2] + START_FRACTION_HIGH * half


def drawer_normalized(q: float) -> float:
    return 1.0 - q / DRAWER_TRAVEL


def cabinet_normalized(q: float) -> float:
    return 1.0 - q / (np.pi / 2)


def drawer_front_y(q: float) -> float:
    """Outer face of the drawer's front panel at joint position ``q``."""
    return DRAWER_CLOSED_FRONT_Y + DRAWER_TRAVEL - q


def drawer_interior(q: float) -> tuple[np.ndarray, np.ndarray]:
    """Low and high xyz corners of the drawer's inside at ``q`` (z up to the side walls' top)."""
    front = drawer_front_y(q)
    low = np.array([DRAWER_X - DRAWER_WIDTH / 2 + DRAWER_WALL, front - DRAWER_DEPTH + DRAWER_WALL, DRAWER_FLOOR_Z])
    high = np.array(
        [DRAWER_X + DRAWER_WIDTH / 2 - DRAWER_WALL, front - DRAWER_WALL, DRAWER_BOTTOM_Z + DRAWER_SIDE_HEIGHT]
    )
    return low, high


def drawer_handle(q: float, outward: float = HANDLE_GRASP) -> np.ndarray:
    """A point of the drawer handle post at ``q``, ``outward`` m in front of the drawer front (default: the grasp point)."""
    return np.array([DRAWER_X, drawer_front_y(q) + outward, DRAWER_HANDLE_Z])


def cabinet_interior() -> tuple[np.ndarray, np.ndarray]:
    half = CABINET_INTERIOR_SIZE / 2
    low = np.array([*(CABINET_INTERIOR_CENTER - half), DESK_TOP_Z])
    high = np.array([*(CABINET_INTERIOR_CENTER + half), DESK_TOP_Z + CABINET_HEIGHT])
    return low, high


def door_rotation(q: float) -> np.ndarray:
    """2x2 rotation of the door about its hinge: q = 0 points the door along +y, growing q turns it toward -x."""
    c, s = np.cos(q), np.sin(q)
    return np.array([[c, -s], [s, c]])


def door_handle(q: float, outward: float = DOOR_THICKNESS / 2 + HANDLE_GRASP) -> np.ndarray:
    """A point of the door handle post at hinge angle ``q``, ``outward`` m from the door's mid-plane (default: the grasp point)."""
    local = np.array([outward, DOOR_WIDTH - DOOR_HANDLE_FROM_EDGE])
    xy = HINGE[:2] + door_rotation(q) @ local
    return np.array([*xy, HINGE[2] + CABINET_HEIGHT / 2])


def in_box(point: np.ndarray, low: np.ndarray, high: np.ndarray, fraction: float = 1.0) -> bool:
    centre, half = (low + high) / 2, fraction * (high - low) / 2
    return bool(np.all(np.abs(point - centre) <= half))


def block_in_drawer(pos: np.ndarray, drawer_q: float) -> bool:
    """'In drawer': inside the drawer's interior (x, y) and below its rim."""
    low, high = drawer_interior(drawer_q)
    return in_box(pos[:2], low[:2], high[:2]) and pos[2] < high[2] + 0.01


def block_in_cabinet(pos: np.ndarray) -> bool:
    """'In cabinet': inside 95 % of the interior box (x, y) and below its top."""
    low, high = cabinet_interior()
    return in_box(pos[:2], low[:2], high[:2], 0.95) and pos[2] < high[2]


def block_free(pos: np.ndarray) -> bool:
    """'Free': on the desk top inside the start box (a little margin), not in the drawer or cabinet."""
    low, high = start_area()
    return in_box(pos[:2], low - 0.01, high + 0.01) and abs(pos[2] - DESK_TOP_Z) < 0.08


@dataclass(frozen=True)
class PlayroomStart:
    """The objects of a Playroom3D start: the block, and whether the drawer and the cabinet start open."""

    box: BoxStart
    drawer_open: bool
    cabinet_open: bool

    @property
    def drawer_q(self) -> float:
        return DRAWER_OPEN_Q if self.drawer_open else DRAWER_CLOSED_Q

    @property
    def cabinet_q(self) -> float:
        return CABINET_OPEN_Q if self.cabinet_open else CABINET_CLOSED_Q


class Desk:
    """The desk top, four legs (visual only) and the cabinet shell: the Playroom3D scene."""

    def build(self, b) -> tuple[int, list[int]]:
        """(desk id, cabinet shell ids): the robot passes through the shell, not the desk."""
        half = [(DESK_X[1] - DESK_X[0]) / 2, (DESK_Y[1] - DESK_Y[0]) / 2, DESK_THICKNESS / 2]
        centre = [np.mean(DESK_X), np.mean(DESK_Y), DESK_TOP_Z - DESK_THICKNESS / 2]
        desk = static_box(b, centre, half, DESK_COLOR, RELEASED_SURFACE_CONTACT)
        leg_half = [LEG_SIZE / 2, LEG_SIZE / 2, (DESK_TOP_Z - DESK_THICKNESS) / 2]
        leg_visual = b.createVisualShape(pybullet.GEOM_BOX, halfExtents=leg_half, rgbaColor=DESK_COLOR)
        for x in (DESK_X[0] + LEG_SIZE, DESK_X[1] - LEG_SIZE):
            for y in (DESK_Y[0] + LEG_SIZE, DESK_Y[1] - LEG_SIZE):
                b.createMultiBody(0.0, -1, leg_visual, [x, y, leg_half[2]])
        low, high = cabinet_interior()
        t = SHELL_THICKNESS
        cx, cy = CABINET_INTERIOR_CENTER
        hx, hy, hz = CABINET_INTERIOR_SIZE[0] / 2, CABINET_INTERIOR_SIZE[1] / 2, CABINET_HEIGHT / 2
        zc = DESK_TOP_Z + hz
        parts = [
            ((cx, low[1] - t / 2, zc), (hx + t, t / 2, hz)),  # back
            ((low[0] - t / 2, cy, zc), (t / 2, hy, hz)),  # left side
            ((high[0] + t / 2, cy, zc), (t / 2, hy, hz)),  # right side (the hinge side)
            ((cx, cy - t / 2, high[2] + t / 2), (hx + t, hy + t / 2, t / 2)),  # top
        ]
        shell = [static_box(b, c, e, CABINET_COLOR, RELEASED_SURFACE_CONTACT) for c, e in parts]
        return desk, shell

    @staticmethod
    def start_area() -> tuple[np.ndarray, np.ndarray]:
        return start_area()

    @staticmethod
    def outside(pos: np.ndarray) -> bool:
        """The block fell off the desk (and is not in the drawer) or left the furniture."""
        x_out = not (DESK_X[0] - FALL_MARGIN <= pos[0] <= DESK_X[1] + FALL_MARGIN)
        y_out = not (DESK_Y[0] - FALL_MARGIN <= pos[1] <= drawer_front_y(DRAWER_OPEN_Q) + FALL_MARGIN)
        return bool(x_out or y_out or pos[2] < DRAWER_FLOOR_Z - FALL_MARGIN)


def _compound(b, parts, color):
    """Collision and visual shapes of boxes ``[(centre, half extents), ...]`` in one link frame."""
    centres = [list(c) for c, _ in parts]
    halves = [list(h) for _, h in parts]
    n = len(parts)
    collision = b.createCollisionShapeArray(
        [pybullet.GEOM_BOX] * n, halfExtents=halves, collisionFramePositions=centres
    )
    colors = [HANDLE_COLOR if i == n - 1 else color for i in range(n)]  # the last part is the handle
    visual = b.createVisualShapeArray(
        [pybullet.GEOM_BOX] * n, halfExtents=halves, visualFramePositions=centres, rgbaColors=colors
    )
    return collision, visual


def _one_joint_body(b, base_pos, parts, color, mass, joint_type, axis) -> int:
    """A fixed, shapeless base with one moving link made of boxes."""
    collision, visual = _compound(b, parts, color)
    return b.createMultiBody(
        0.0,
        -1,
        -1,
        list(base_pos),
        linkMasses=[mass],
        linkCollisionShapeIndices=[collision],
        linkVisualShapeIndices=[visual],
        linkPositions=[[0, 0, 0]],
        linkOrientations=[[0, 0, 0, 1]],
        linkInertialFramePositions=[[0, 0, 0]],
        linkInertialFrameOrientations=[[0, 0, 0, 1]],
        linkParentIndices=[0],
        linkJointTypes=[joint_type],
        linkJointAxis=[list(axis)],
    )


class Playroom:
    """The Playroom3D objects: the block (a :class:`Box`), the drawer and the cabinet door.

    ``environment_state`` = the box's 15 entries, then drawer q, drawer q-dot, cabinet q, cabinet q-dot.
    """

    def __init__(self, start_in: str = "free"):
        self.start_in = start_in  # where the block starts: "free", "drawer" or "cabinet"
        self.box = Box()
        self.bullet = None
        self.drawer: int | None = None
        self.cabinet: int | None = None

    @property
    def body(self) -> int | None:
        return self.box.body

    @body.setter
    def body(self, value) -> None:
        self.box.body = value
        if value is None:
            self.drawer = self.cabinet = None

    @property
    def bodies(self) -> list[int]:
        """What the robot's contacts count with: the block, the drawer and the door (handles included)."""
        return [self.box.body, self.drawer, self.cabinet]

    @property
    def size(self) -> np.ndarray:
        return self.box.size

    @property
    def mass(self) -> float:
        return self.box.mass

    def draw_start(
        self, rng: np.random.Generator, low: np.ndarray, high: np.ndarray, fixed_mass: bool
    ) -> PlayroomStart:
        """The block (as Block3D's, in the start box), then drawer and cabinet open or closed with probability 0.5 each."""
        box = Box.draw_start(rng, low, high, fixed_mass)
        drawer_open, cabinet_open = bool(rng.random() < 0.5), bool(rng.random() < 0.5)
        start = PlayroomStart(box, drawer_open, cabinet_open)
        if self.start_in == "drawer":
            ilow, ihigh = drawer_interior(start.drawer_q)
            margin = 0.045
            xy = rng.uniform(ilow[:2] + margin, ihigh[:2] - margin)
            box = replace(box, pos=(float(xy[0]), float(xy[1]), float(DRAWER_FLOOR_Z + box.size[2] / 2 + 0.001)))
        elif self.start_in == "cabinet":
            ilow, ihigh = cabinet_interior()
            margin = np.array([0.06, 0.045])
            xy = rng.uniform(ilow[:2] + margin, ihigh[:2] - margin)
            box = replace(box, pos=(float(xy[0]), float(xy[1]), box.pos[2]))
        return replace(start, box=box)

    def build(self, b, start: PlayroomStart) -> int:
        self.bullet = b
        self.box.build(b, start.box)
        w, d, t = DRAWER_WIDTH / 2, DRAWER_DEPTH, DRAWER_WALL
        hs, hf = DRAWER_SIDE_HEIGHT / 2, DRAWER_FRONT_HEIGHT / 2
        drawer_parts = [  # link frame: front panel's outer face (y = 0), centre x, drawer bottom (z = 0)
            ((0, -d / 2, t / 2), (w, d / 2, t / 2)),  # floor
            ((0, -t / 2, hf), (w, t / 2, hf)),  # front
            ((0, -d + t / 2, hs), (w, t / 2, hs)),  # back
            ((-w + t / 2, -d / 2, hs), (t / 2, d / 2, hs)),  # left
            ((w - t / 2, -d / 2, hs), (t / 2, d / 2, hs)),  # right
            (
                (0, HANDLE_PROTRUSION / 2, DRAWER_HANDLE_Z - DRAWER_BOTTOM_Z),
                (HANDLE_WIDTH / 2, HANDLE_PROTRUSION / 2, HANDLE_HEIGHT / 2 * 0.75),
            ),  # handle post
        ]
        base = (DRAWER_X, drawer_front_y(DRAWER_OPEN_Q), DRAWER_BOTTOM_Z)  # link at q = 0 (open)
        self.drawer = _one_joint_body(
            b, base, drawer_parts, DRAWER_COLOR, DRAWER_MASS, pybullet.JOINT_PRISMATIC, (0, -1, 0)
        )
        door_parts = [  # link frame: hinge; at q = 0 the door runs along +y, its outside faces +x
            (
                (0, DOOR_WIDTH / 2, CABINET_HEIGHT / 2 - DOOR_GAP),
                (DOOR_THICKNESS / 2, DOOR_WIDTH / 2, CABINET_HEIGHT / 2 - DOOR_GAP),
            ),
            (
                (DOOR_THICKNESS / 2 + HANDLE_PROTRUSION / 2, DOOR_WIDTH - DOOR_HANDLE_FROM_EDGE, CABINET_HEIGHT / 2),
                (HANDLE_PROTRUSION / 2, HANDLE_WIDTH / 2, HANDLE_HEIGHT / 2),
            ),  # handle post
        ]
        self.cabinet = _one_joint_body(
            b, HINGE, door_parts, CABINET_COLOR, DOOR_MASS, pybullet.JOINT_REVOLUTE, (0, 0, 1)
        )
        for body, (lo, hi), force, q in (
            (self.drawer, (DRAWER_OPEN_Q, DRAWER_CLOSED_Q), DRAWER_FRICTION_FORCE, start.drawer_q),
            (self.cabinet, (CABINET_OPEN_Q, CABINET_CLOSED_Q), DOOR_FRICTION_TORQUE, start.cabinet_q),
        ):
            b.changeDynamics(body, 0, jointLowerLimit=lo, jointUpperLimit=hi, lateralFriction=HANDLE_FRICTION)
            b.setJointMotorControl2(body, 0, pybullet.VELOCITY_CONTROL, targetVelocity=0.0, force=force)
            b.resetJointState(body, 0, q)
        return self.box.body

    def ignore(self, b, bodies: list[int]) -> None:
        """The drawer and the door pass through ``bodies`` (the desk and the shell) and each other."""
        for mover in (self.drawer, self.cabinet):
            for other in bodies:
                for link in (-1, 0):
                    b.setCollisionFilterPair(mover, other, link, -1, 0)
        for a in (-1, 0):
            for c in (-1, 0):
                b.setCollisionFilterPair(self.drawer, self.cabinet, a, c, 0)

    def joints(self) -> np.ndarray:
        b = self.bullet
        (dq, dqd, *_), (cq, cqd, *_) = b.getJointState(self.drawer, 0), b.getJointState(self.cabinet, 0)
        return np.array([dq, dqd, cq, cqd])

    def state(self) -> np.ndarray:
        return np.concatenate([self.box.state(), self.joints()]).astype(np.float32)

    @staticmethod
    def position(state: np.ndarray) -> np.ndarray:
        return state[0:3]

    @staticmethod
    def tracked_parts(states: np.ndarray) -> list[TrackedPart]:
        """The block, and the drawer's and the door's fronts and handle posts, per frame of ``states`` (N, 19):
        the furniture follows the tracked joint positions."""
        n = len(states)
        drawer_q, door_q = states[:, DRAWER_Q].astype(np.float64), states[:, CABINET_Q].astype(np.float64)
        front_y = drawer_front_y(drawer_q)
        fixed = np.broadcast_to(np.eye(3), (n, 3, 3))
        door_turn = yaw_matrices(door_q)

        def drawer_part(y_from_front: float, z: float, half: tuple, limits) -> TrackedPart:
            centre = np.stack([np.full(n, DRAWER_X), front_y + y_from_front, np.full(n, z)], axis=-1)
            return TrackedPart(centre, fixed, np.tile(half, (n, 1)), limits)

        def door_part(local: tuple, half: tuple, limits) -> TrackedPart:  # local (x, y, z) in the hinge frame
            centre = HINGE + np.einsum("nij,j->ni", door_turn, np.array(local))
            return TrackedPart(centre, door_turn, np.tile(half, (n, 1)), limits)

        front_half = DRAWER_FRONT_HEIGHT / 2
        door_half = CABINET_HEIGHT / 2 - DOOR_GAP
        return [
            *Box.tracked_parts(states),
            drawer_part(
                -DRAWER_WALL / 2,
                DRAWER_BOTTOM_Z + front_half,
                (DRAWER_WIDTH / 2, DRAWER_WALL / 2, front_half),
                FURNITURE_TRACKING,
            ),
            drawer_part(
                HANDLE_PROTRUSION / 2,
                DRAWER_HANDLE_Z,
                (HANDLE_WIDTH / 2, HANDLE_PROTRUSION / 2, HANDLE_HEIGHT / 2),
                FURNITURE_TRACKING,
            ),
            door_part(
                (0.0, DOOR_WIDTH / 2, door_half), (DOOR_THICKNESS / 2, DOOR_WIDTH / 2, door_half), FURNITURE_TRACKING
            ),
            door_part(
                (DOOR_THICKNESS / 2 + HANDLE_PROTRUSION / 2, DOOR_WIDTH - DOOR_HANDLE_FROM_EDGE, CABINET_HEIGHT / 2),
                (HANDLE_PROTRUSION / 2, HANDLE_WIDTH / 2, HANDLE_HEIGHT / 2),
                FURNITURE_TRACKING,
            ),
        ]

    @staticmethod
    def is_settled(state: np.ndarray) -> bool:
        """Block upright and resting on the desk or the drawer floor; drawer and door at rest."""
        tilt = quat_angle(euler_to_quat(state[6:9]), euler_to_quat([0, 0, state[8]]))
        rests = min(abs(state[2] - (z + state[14] / 2)) for z in (DESK_TOP_Z, DRAWER_FLOOR_Z)) < 0.005
        still = abs(state[DRAWER_QD]) < 0.01 and abs(state[CABINET_QD]) < 0.01
        return bool(tilt < MAX_START_TILT and rests and still)

    @staticmethod
    def position_error(state: np.ndarray, goal: np.ndarray) -> float:
        return Box.position_error(state, goal)

    @staticmethod
    def angle_error(state: np.ndarray, goal: np.ndarray) -> float:
        return Box.angle_error(state, goal)
