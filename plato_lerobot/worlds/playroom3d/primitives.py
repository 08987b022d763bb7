"""Scripted Playroom3D primitives: push left/right, block to / from the drawer and the cabinet, drawer and cabinet open / close.

The released sequential meta-policy (docs/reference.md, 'Playroom3D primitives'): before each
primitive the feasible options are listed from the scene's pre-conditions (drawer open <=> its
normalised position > 0.5, cabinet open <=> > 0.75; the block free on the desk, in the drawer or
in the cabinet) and one is drawn with the released weights (push 0.5, the four block moves 2 each,
drawer and cabinet moves 1, 0.3 right after a move of the same furniture). Every primitive runs on
the Block3D machinery (``worlds/panda/block_primitives.py``: one uniform-velocity waypoint per motion phase,
reach via a frame above, grasp, release and retreat); this module adds the furniture's targets,
which it reads from ``worlds/playroom3d/furniture.py`` (never from the env).
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass, replace

import numpy as np

from plato_lerobot.play.primitive import Primitive, Waypoints
from plato_lerobot.worlds.panda.block_primitives import (
    DIRECTIONS,
    LIFT_TOLERANCE,
    MOTION_SPEED,
    MOTION_STEPS,
    POSITION_TOLERANCE,
    PUSH_EE_HEIGHT,
    PUSH_GRIPPER,
    RETREAT_SPEED,
    VIA_TOLERANCE,
    Choice,
    Scene as TabletopScene,
    approach,
    base_ray,
    close_gripper,
    go,
    grasp_yaws,
    reach_yaw,
    release_and_retreat,
)
from plato_lerobot.worlds.panda.robot import GRIPPER_CLOSED
from plato_lerobot.worlds.panda.scene import DT
from plato_lerobot.worlds.playroom3d import furniture as room

PUSH, TO, FROM, DRAWER, CABINET = "push", "to", "from", "drawer", "cabinet"
CHAIN_LENGTH = (4, 10)  # released Playroom: 4-9 primitives per episode
PLAYROOM_RETREAT_STEPS = (6, 12)  # released Playroom retreat randint range
WEIGHTS = {PUSH: 0.5, TO: 2.0, FROM: 2.0, DRAWER: 1.0, CABINET: 1.0}
REPEAT_WEIGHT = 0.3  # a drawer (cabinet) move right after a drawer (cabinet) move
TIMEOUT_STEPS = 160  # ours: the released meta-policy's 120 cuts the longer carries short
MOVE_CAP = 40
ARC_STEP = 0.1  # rad between the waypoints of the door's arc
ARC_CAP = 6  # steps per arc waypoint
ARC_TOLERANCE = 0.01
DOOR_CLEARANCE = 0.05  # m: a block this far outside the door's sweep does not block it
MIN_PUSH_ROOM = 0.05  # m the block can move inside the start box for a push to be feasible
STUCK_MARGIN = 0.02  # released: a block in the drawer within this of the desk's front edge is 'stuck'
CARRY_HEIGHT = (0.04, 0.08)  # block bottom above the desk top while crossing into the drawer


@dataclass(frozen=True)
class PlayroomScene(TabletopScene):
    """A Block3D scene plus the drawer and cabinet joint positions."""

    drawer_q: float = room.DRAWER_CLOSED_Q
    cabinet_q: float = room.CABINET_CLOSED_Q

    @classmethod
    def from_obs(cls, obs: dict) -> PlayroomScene:
        state = obs["environment_state"].astype(np.float64)
        return replace(
            super().from_obs(obs), drawer_q=float(state[room.DRAWER_Q]), cabinet_q=float(state[room.CABINET_Q])
        )

    @property
    def drawer_open(self) -> bool:
        return room.drawer_normalized(self.drawer_q) > room.DRAWER_OPEN_THRESHOLD

    @property
    def cabinet_open(self) -> bool:
        return room.cabinet_normalized(self.cabinet_q) > room.CABINET_OPEN_THRESHOLD

    @property
    def block_free(self) -> bool:
        return room.block_free(self.obj_pos)

    @property
    def in_drawer(self) -> bool:
        return room.block_in_drawer(self.obj_pos, self.drawer_q)

    @property
    def in_cabinet(self) -> bool:
        return room.block_in_cabinet(self.obj_pos)

    @property
    def stuck(self) -> bool:
        """In the drawer but (partly) under the desk top: the released 'stuck' test."""
        return self.in_drawer and self.obj_pos[1] <= room.DESK_Y[1] + STUCK_MARGIN + self.extent[1] / 2

    @property
    def blocks_door(self) -> bool:
        """The block stands where the door sweeps (outside the cabinet)."""
        reach = room.DOOR_WIDTH + DOOR_CLEARANCE + np.linalg.norm(self.extent[:2]) / 2
        return not self.in_cabinet and np.linalg.norm(self.obj_pos[:2] - room.HINGE[:2]) < reach


def push_room(scene: PlayroomScene, direction: str) -> float:
    """How far the block can move in ``direction`` and stay inside the start box."""
    low, high = room.start_area()
    d = DIRECTIONS[direction][0]
    return float(high[0] - scene.obj_pos[0]) if d > 0 else float(scene.obj_pos[0] - low[0])


def feasible_choices(scene: PlayroomScene) -> list[Choice]:
    """The released pre-conditions of each option."""
    choices = []
    if scene.block_free:
        choices += [Choice(PUSH, d) for d in ("left", "right") if push_room(scene, d) > MIN_PUSH_ROOM]
        if scene.drawer_open:
            choices.append(Choice(TO, DRAWER))
        if scene.cabinet_open:
            choices.append(Choice(TO, CABINET))
    if scene.in_drawer and scene.drawer_open and not scene.stuck:
        choices.append(Choice(FROM, DRAWER))
    if scene.in_cabinet and scene.cabinet_open:
        choices.append(Choice(FROM, CABINET))
    choices.append(Choice(DRAWER, "close" if scene.drawer_open else "open"))
    if not scene.blocks_door:
        choices.append(Choice(CABINET, "close" if scene.cabinet_open else "open"))
    return choices


def choice_weights(choices: list[Choice], previous: Choice | None) -> np.ndarray:
    """Released option weights; a push's 0.5 is shared by its feasible directions."""
    pushes = sum(c.kind == PUSH for c in choices)
    weights = []
    for c in choices:
        w = WEIGHTS[c.kind] / (pushes if c.kind == PUSH else 1)
        if previous is not None and c.kind in (DRAWER, CABINET) and previous.kind == c.kind:
            w = REPEAT_WEIGHT
        weights.append(w)
    return np.array(weights)


def draw_choice(
    scene: PlayroomScene, choices: list[Choice], rng: np.random.Generator, previous: Choice | None = None
) -> Choice:
    """The released weighted sequential meta-policy (``choice_weights``), for the demonstrator."""
    p = choice_weights(choices, previous)
    return choices[rng.choice(len(choices), p=p / p.sum())]


# --- Primitives -----------------------------------------------------------------------------------


def push(scene: PlayroomScene, choice: Choice, rng, retreat_distance: float) -> Waypoints:
    """Push along x (released: x only), clipped so the block stays in the start box."""
    d = np.array([*DIRECTIONS[choice.direction], 0.0])
    yaw = reach_yaw(base_ray(scene), 0.0)
    start = scene.obj_pos - d * 1.3 * scene.extent[0]
    start[2] = scene.bottom + PUSH_EE_HEIGHT
    scene = yield from approach(scene, start, yaw, PUSH_GRIPPER, rng)
    gap = 0.8 * scene.extent[0]  # the ee starts this much farther from the block's far side than the block moves
    distance = min(
        rng.uniform(*MOTION_SPEED) * rng.integers(*MOTION_STEPS) * DT, push_room(scene, choice.direction) + gap
    )
    target = scene.ee_pos + d * distance
    target[2] = start[2]
    scene = yield from go(scene, target, yaw, PUSH_GRIPPER, POSITION_TOLERANCE, MOVE_CAP)
    retreat = -d + np.array([0.0, 0.0, rng.uniform(0.06, 0.1)])
    yield from release_and_retreat(scene, yaw, retreat, retreat_distance / 1.5)  # released: retreat steps / 1.5


def grasp_block(
    scene: PlayroomScene, rng
) -> Generator[np.ndarray, PlayroomScene, tuple[PlayroomScene, np.ndarray, float]]:
    """Top grasp closing the fingers along the box axis nearest world x (the drawer and cabinet are shallow in y)."""
    yaws = grasp_yaws(scene)
    yaw = max(yaws, key=lambda y: abs(np.sin(y)))
    position = scene.obj_pos.copy()
    position[2] = max(scene.top - 0.012, scene.bottom + 0.016)
    scene = yield from approach(scene, position, yaw, 0.0, rng)
    scene = yield from close_gripper(scene, position, yaw)
    return scene, position, yaw


def carry(scene: PlayroomScene, rng, path: list[np.ndarray], retreat: np.ndarray, retreat_distance: float) -> Waypoints:
    """Grasp the block, move it through ``path`` (block-centre points, the last is the drop), release, retreat."""
    start_obj = scene.obj_pos.copy()
    scene, position, yaw = yield from grasp_block(scene, rng)
    offset = position - start_obj
    for point in path[:-1]:
        scene = yield from go(scene, point + offset, yaw, GRIPPER_CLOSED, LIFT_TOLERANCE, MOVE_CAP)
    scene = yield from go(scene, path[-1] + offset, yaw, GRIPPER_CLOSED, 2 * POSITION_TOLERANCE, MOVE_CAP)
    yield from release_and_retreat(scene, yaw, retreat, retreat_distance)


def free_point(rng, height: float) -> np.ndarray:
    """A random drop point in the start box for a block of ``height``."""
    low, high = room.start_area()
    return np.array([*rng.uniform(low, high), room.DESK_TOP_Z + height / 2 + 0.01])


def to_drawer(scene: PlayroomScene, rng, retreat_distance: float) -> Waypoints:
    h = scene.extent[2]
    low, high = room.drawer_interior(scene.drawer_q)
    centre = (low + high) / 2
    drop = np.array(
        [centre[0] + rng.uniform(-0.03, 0.03), centre[1] + rng.uniform(0.01, 0.04), room.DRAWER_FLOOR_Z + h / 2 + 0.02]
    )
    carry_z = room.DESK_TOP_Z + h / 2 + rng.uniform(*CARRY_HEIGHT)
    lift = np.array([*scene.obj_pos[:2], carry_z])
    above = np.array([*drop[:2], carry_z])
    yield from carry(scene, rng, [lift, above, drop], np.array([0.0, 0.1, 1.0]), retreat_distance)


def to_cabinet(scene: PlayroomScene, rng, retreat_distance: float) -> Waypoints:
    h = scene.extent[2]
    centre = room.CABINET_INTERIOR_CENTER
    xy = centre + rng.uniform([-0.04, 0.02], [-0.02, 0.025])  # released target offsets
    carry_z = room.DESK_TOP_Z + h / 2 + rng.uniform(0.03, 0.05)
    lift = np.array([*scene.obj_pos[:2], carry_z])
    front = np.array([xy[0], room.CABINET_FRONT_Y + 0.06, carry_z])  # x first, then straight in
    inside = np.array([*xy, carry_z])
    drop = np.array([*xy, room.DESK_TOP_Z + h / 2 + 0.015])
    yield from carry(scene, rng, [lift, front, inside, drop], np.array([0.0, 1.0, 1.0]), retreat_distance)


def from_drawer(scene: PlayroomScene, rng, retreat_distance: float) -> Waypoints:
    h = scene.extent[2]
    lift = scene.obj_pos + rng.uniform([-0.01, 0.01, 0.15], [0.01, 0.03, 0.2])  # released lift
    drop = free_point(rng, h)
    yield from carry(scene, rng, [lift, drop], rng.uniform([-0.3, 0.5, 0.7], [0.3, 1.0, 1.0]), retreat_distance)


def from_cabinet(scene: PlayroomScene, rng, retreat_distance: float) -> Waypoints:
    h = scene.extent[2]
    carry_z = room.DESK_TOP_Z + h / 2 + rng.uniform(0.02, 0.04)
    lift = np.array([*scene.obj_pos[:2], carry_z])
    out = np.array([scene.obj_pos[0], room.CABINET_FRONT_Y + 0.06, carry_z])
    drop = free_point(rng, h)
    yield from carry(scene, rng, [lift, out, drop], np.array([0.0, 1.0, 1.0]), retreat_distance)


def handle_grasp(scene: PlayroomScene, handle: np.ndarray, yaw: float, via_height: float, rng):
    """Open, go above the handle, down onto it, close the fingers on it."""
    above = handle + np.array([0.0, 0.0, via_height])
    scene = yield from go(scene, above, yaw, 0.0, VIA_TOLERANCE, MOVE_CAP // 2)
    scene = yield from go(scene, handle, yaw, 0.0, POSITION_TOLERANCE, MOVE_CAP // 2)
    return (yield from close_gripper(scene, handle, yaw))


def drawer_move(scene: PlayroomScene, choice: Choice, rng, retreat_distance: float) -> Waypoints:
    """Grasp the drawer handle and pull it out (open) or push it in (close) to a random end position."""
    q0 = scene.drawer_q
    normalized = rng.uniform(0.9, 1.0) if choice.direction == "open" else rng.uniform(0.0, 0.08)
    q1 = (1.0 - normalized) * room.DRAWER_TRAVEL
    yaw = -np.pi / 2  # fingers close along x, around the handle post
    handle = room.drawer_handle(q0) + np.array([rng.uniform(-0.005, 0.005), 0.0, rng.uniform(-0.004, 0.0)])
    scene = yield from handle_grasp(scene, handle, yaw, rng.uniform(0.08, 0.18), rng)
    target = handle + np.array([0.0, q0 - q1, 0.0])
    scene = yield from go(scene, target, yaw, GRIPPER_CLOSED, POSITION_TOLERANCE, MOVE_CAP)
    retreat = np.array([rng.uniform(-0.15, 0.15), rng.uniform(0.0, 0.1), rng.uniform(0.1, 0.2)])
    yield from release_and_retreat(scene, yaw, retreat, retreat_distance)


def cabinet_move(scene: PlayroomScene, choice: Choice, rng, retreat_distance: float) -> Waypoints:
    """Grasp the door handle and sweep it on its arc about the hinge to open (0) or closed (pi/2 - 0.1)."""
    q0 = scene.cabinet_q
    q1 = rng.uniform(0.0, 0.05) if choice.direction == "open" else room.CABINET_CLOSED_Q - rng.uniform(0.0, 0.03)
    dz = rng.uniform(-0.005, 0.005)
    grip = lambda q: room.door_handle(q) + np.array([0.0, 0.0, dz])  # noqa: E731
    via = room.DESK_TOP_Z + room.CABINET_HEIGHT + rng.uniform(0.06, 0.12) - grip(q0)[2]  # over the door's top
    scene = yield from handle_grasp(scene, grip(q0), q0 - np.pi, via, rng)
    n = max(1, int(np.ceil(abs(q1 - q0) / ARC_STEP)))
    for q in np.linspace(q0, q1, n + 1)[1:]:
        scene = yield from go(scene, grip(q), q - np.pi, GRIPPER_CLOSED, ARC_TOLERANCE, ARC_CAP)
    scene = yield from go(scene, grip(q1), q1 - np.pi, GRIPPER_CLOSED, POSITION_TOLERANCE, ARC_CAP)
    if choice.direction == "close":
        retreat = np.array([rng.uniform(-0.1, 0.3), rng.uniform(0.4, 0.6), rng.uniform(0.0, 0.2)])
    else:
        retreat = np.array([rng.uniform(0.1, 0.2), rng.uniform(0.2, 0.4), rng.uniform(0.2, 0.4)])
    yield from release_and_retreat(scene, q1 - np.pi, retreat, retreat_distance)


def make_primitive(scene: PlayroomScene, choice: Choice, rng: np.random.Generator, single: bool = False) -> Primitive:
    """Draw the random parameters of ``choice`` and return the running primitive (``single``: no retreat)."""
    retreat_distance = 0.0 if single else RETREAT_SPEED * int(rng.integers(*PLAYROOM_RETREAT_STEPS)) * DT
    if choice.kind == PUSH:
        steps = push(scene, choice, rng, retreat_distance)
    elif choice.kind == DRAWER:
        steps = drawer_move(scene, choice, rng, retreat_distance)
    elif choice.kind == CABINET:
        steps = cabinet_move(scene, choice, rng, retreat_distance)
    else:
        moves = {
            (TO, DRAWER): to_drawer,
            (TO, CABINET): to_cabinet,
            (FROM, DRAWER): from_drawer,
            (FROM, CABINET): from_cabinet,
        }
        steps = moves[(choice.kind, choice.direction)](scene, rng, retreat_distance)
    return Primitive(choice, steps, TIMEOUT_STEPS)


Scene = PlayroomScene  # the library's scene
KINDS = (PUSH, TO, FROM, DRAWER, CABINET)
