"""Scripted Block2D primitives: push, pull (lift = pull up), tip and side-rotate.

Each primitive is a generator of *waypoint actions* ``(target_x, target_y, grab)`` that the
world's P-law controller tracks (docs/notes.md, "Block2D": the released primitives' stages and
parameters, and the P-law). Two labelings of the same stages (``labels``):

* ``phase`` (default, what the released code's policies regress): each stage yields its own
  target and holds it for the stage: a reach targets block + offset, a move (push, pull, lift,
  drop, retreat) the end point of its motion, a wait the position it starts at. The world's
  P-law executes exactly these targets, so what a policy learns is what the world executes
  and replaying a recording reproduces it bit for bit. A stage's target changes only when the
  stage does (about one frame in six), so it cannot be read off the ego's current velocity.
* ``carrot`` (ablation): every desired velocity ``v`` of the released velocity profiles
  becomes the one-step waypoint ``pos + v / KP``, which the P-law maps back to exactly ``v``.
  It changes almost every frame and is predicted by the ego's own velocity, so policies learn
  to copy their input (a copycat that stands still at a start at rest).

A primitive is chosen as a :class:`Choice` (kind + side of the block the ego works from);
:func:`feasible_choices` applies the released code's feasibility filters, :func:`make_primitive`
draws the random parameters and returns a :class:`Primitive` that is stepped with scenes.
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass

import numpy as np

from plato_lerobot.play.primitive import Primitive, Waypoints
from plato_lerobot.worlds.block2d import constants as world

# Kinds of primitive (the ``kind`` of a Choice).
PUSH, PULL, TIP, SIDE_ROTATE = "push", "pull", "tip", "side_rotate"
KINDS = (PUSH, PULL, TIP, SIDE_ROTATE)
# Sides of the block the ego can work from, as unit directions from the block centre.
SIDES = {"left": (-1, 0), "right": (1, 0), "top": (0, 1), "bottom": (0, -1)}

REACH_SPEED = 60.0  # px/s per axis while reaching
VELOCITY_SMOOTHING = 0.8  # reach velocity = 0.8 desired + 0.2 current
ON_GROUND_HEIGHT = 20.0  # a block whose bbox bottom is below this is "on the ground"
WALL_MARGIN = 5.0  # primitives moving into a wall closer than this are infeasible
TIMEOUT_STEPS = 100  # per-primitive step limit (Block2D)
RETREAT_STEPS = (5, 12)  # randint range of retreat steps in play
WAIT_STEPS = 6  # zero-motion steps after a push / pull
SIDE_ROTATE_DROP_SPEED = 80.0  # px/s
PHASE, CARROT = "phase", "carrot"
ACTION_LABELS = (PHASE, CARROT)  # see the module docstring


@dataclass(frozen=True)
class Scene:
    """What a primitive looks at each step, parsed from a Block2D observation."""

    ego_pos: np.ndarray
    ego_vel: np.ndarray
    block_pos: np.ndarray
    block_size: np.ndarray  # (w, h) of the block itself
    bbox: np.ndarray  # axis-aligned bounds of the (rotated) block: left, right, bottom, top

    @classmethod
    def from_obs(cls, obs: dict) -> Scene:
        agent, block = obs["agent_pos"], obs["environment_state"]
        pos, angle, size = block[0:2], float(block[4]), block[6:8]
        return cls(
            ego_pos=agent[0:2].astype(np.float64),
            ego_vel=agent[2:4].astype(np.float64),
            block_pos=pos.astype(np.float64),
            block_size=size.astype(np.float64),
            bbox=world.rotated_box_bounds(pos, size, angle),
        )

    @property
    def bbox_size(self) -> np.ndarray:
        return np.array([self.bbox[1] - self.bbox[0], self.bbox[3] - self.bbox[2]])

    @property
    def bbox_centre(self) -> np.ndarray:
        return np.array([(self.bbox[0] + self.bbox[1]) / 2, (self.bbox[2] + self.bbox[3]) / 2])

    @property
    def on_ground(self) -> bool:
        return self.bbox[2] < ON_GROUND_HEIGHT


@dataclass(frozen=True)
class Choice:
    """A primitive kind applied from one side of the block; its name is the task label."""

    kind: str
    side: str

    @property
    def name(self) -> str:
        dx, dy = SIDES[self.side]
        if self.kind == PUSH:  # moves along -offset
            return "push_left" if dx > 0 else "push_right"
        if self.kind == PULL:  # moves along +offset
            return {"left": "pull_left", "right": "pull_right", "top": "lift", "bottom": "pull_down"}[self.side]
        if self.kind == TIP:
            return "tip"
        return f"{self.side}_side_rotate"


# --- Feasibility (docs/reference.md, 'Block2D primitives'; "get_push_pull_lift_tip_srot...") ---


def side_target(scene: Scene, side: str) -> np.ndarray:
    """Ego centre just touching the block's bbox on ``side`` (20 = half the ego size)."""
    dx, dy = SIDES[side]
    half = world.EGO_SIZE / 2 + scene.bbox_size / 2
    return scene.bbox_centre + np.array([dx * half[0], dy * half[1]])


def valid_sides(scene: Scene) -> list[str]:
    """Sides whose target is inside the world and reachable in a straight line past the block."""
    sides = []
    for side in SIDES:
        target = side_target(scene, side)
        inside = np.all(target >= world.EGO_SIZE / 2) and np.all(target <= world.WORLD_SIZE - world.EGO_SIZE / 2)
        if inside and not segment_crosses_box(scene.ego_pos, target, scene.bbox):
            sides.append(side)
    return sides


def segment_crosses_box(a: np.ndarray, b: np.ndarray, bbox: np.ndarray) -> bool:
    """Liang-Barsky test: does the segment a->b pass through the open box (l, r, bottom, top)?"""
    lo, hi = np.array([bbox[0], bbox[2]]), np.array([bbox[1], bbox[3]])
    t0, t1, d = 0.0, 1.0, b - a
    for axis in range(2):
        if abs(d[axis]) < 1e-12:
            if not lo[axis] < a[axis] < hi[axis]:
                return False
            continue
        ta, tb = sorted(((lo[axis] - a[axis]) / d[axis], (hi[axis] - a[axis]) / d[axis]))
        t0, t1 = max(t0, ta), min(t1, tb)
        if t0 >= t1:
            return False
    return True


def motion_direction(choice: Choice) -> np.ndarray:
    """Direction the block is driven in, used to reject moves into a nearby wall."""
    side = np.array(SIDES[choice.side], dtype=float)
    if choice.kind == PUSH:
        return -side
    if choice.kind == PULL:
        return side
    if choice.kind == TIP:
        return np.array([-side[0], 0.0])
    return np.array([0.0, 1.0])


def blocked_by_wall(scene: Scene, direction: np.ndarray) -> bool:
    half_ego = world.EGO_SIZE / 2
    lows = (np.array([scene.bbox[0], scene.bbox[2]]), scene.ego_pos - half_ego)
    highs = (np.array([scene.bbox[1], scene.bbox[3]]), scene.ego_pos + half_ego)
    for axis in range(2):
        if direction[axis] < 0 and min(low[axis] for low in lows) < WALL_MARGIN:
            return True
        if direction[axis] > 0 and max(high[axis] for high in highs) > world.WORLD_SIZE - WALL_MARGIN:
            return True
    return False


def is_feasible(scene: Scene, choice: Choice) -> bool:
    w, h = scene.bbox_size
    horizontal = choice.side in ("left", "right")
    if choice.kind == PUSH and not horizontal:
        return False  # pushes from the top are excluded by the released filters; from below the ego would pass a ledge
    if choice.kind == TIP and not (horizontal and scene.on_ground and h > 1.3 * w):
        return False
    if choice.kind == SIDE_ROTATE and not (horizontal and scene.on_ground):
        return False
    return not blocked_by_wall(scene, motion_direction(choice))


def feasible_choices(scene: Scene) -> list[Choice]:
    sides = valid_sides(scene)
    return [Choice(kind, side) for kind in KINDS for side in sides if is_feasible(scene, Choice(kind, side))]


# --- Running a primitive -------------------------------------------------------------------
# Stages yield waypoints through ``labels`` (PHASE or CARROT, see the module docstring).


def waypoint(target: np.ndarray, grab: float) -> np.ndarray:
    return np.array([target[0], target[1], grab], dtype=np.float32)


def carrot(scene: Scene, velocity: np.ndarray, grab: float) -> np.ndarray:
    """One-step waypoint whose P-law velocity is exactly ``velocity`` (the CARROT labels)."""
    return waypoint(scene.ego_pos + np.asarray(velocity, dtype=float) / world.KP, grab)


def reach(scene: Scene, offset: np.ndarray, tolerance: float, labels: str) -> Generator[np.ndarray, Scene, Scene]:
    """Move to block centre + offset (tracking the block) until within ``tolerance`` px."""
    while np.linalg.norm(scene.block_pos + offset - scene.ego_pos) > tolerance:
        if labels == PHASE:
            scene = yield waypoint(scene.block_pos + offset, grab=0.0)
            continue
        desired = np.clip(world.KP * (scene.block_pos + offset - scene.ego_pos), -REACH_SPEED, REACH_SPEED)
        velocity = VELOCITY_SMOOTHING * desired + (1 - VELOCITY_SMOOTHING) * scene.ego_vel
        scene = yield carrot(scene, velocity, grab=0.0)
    return scene


def move(
    scene: Scene, velocity: np.ndarray, steps: int, grab: float, labels: str
) -> Generator[np.ndarray, Scene, Scene]:
    """The released stage "move at ``velocity`` for ``steps``": PHASE holds its end point."""
    end = scene.ego_pos + np.asarray(velocity, dtype=float) * world.DT * steps
    for _ in range(steps):
        scene = yield waypoint(end, grab) if labels == PHASE else carrot(scene, velocity, grab)
    return scene


def push_or_tip(scene, offset, velocity, push_steps, retreat_dir, speed_scale, retreat_steps, labels) -> Waypoints:
    scene = yield from reach(scene, offset, 0.1 * world.EGO_SIZE, labels)
    scene = yield from move(scene, velocity, push_steps + 1, 0.0, labels)
    scene = yield from move(scene, np.zeros(2), WAIT_STEPS, 0.0, labels)
    yield from move(scene, speed_scale * retreat_dir, retreat_steps, 0.0, labels)


def pull(
    scene, offset, tolerance, speed_scale, pull_steps, wait_steps, retreat_dir, retreat_steps, labels
) -> Waypoints:
    scene = yield from reach(scene, offset, tolerance, labels)
    scene = yield from move(scene, speed_scale * offset, pull_steps + 1, 1.0, labels)
    scene = yield from move(scene, np.zeros(2), wait_steps, 0.0, labels)
    yield from move(scene, speed_scale * retreat_dir, retreat_steps, 0.0, labels)


def side_rotate(scene, offset, speed_scale, up_steps, retreat_dir, retreat_steps, labels) -> Waypoints:
    scene = yield from reach(scene, offset, 0.04 * world.EGO_SIZE, labels)
    up_speed = speed_scale * abs(offset[0])
    scene = yield from move(scene, np.array([0.0, up_speed]), up_steps, 1.0, labels)
    drop_steps = int(0.5 * up_speed * up_steps * world.DT / SIDE_ROTATE_DROP_SPEED / world.DT)
    scene = yield from move(scene, np.array([0.0, -SIDE_ROTATE_DROP_SPEED]), drop_steps, 0.0, labels)
    scene = yield from move(scene, np.zeros(2), 5, 0.0, labels)
    yield from move(scene, speed_scale * retreat_dir, retreat_steps, 0.0, labels)


def make_primitive(
    scene: Scene, choice: Choice, rng: np.random.Generator, single: bool = False, labels: str = PHASE
) -> Primitive:
    """Draw the random parameters of ``choice`` (released values) and return the running primitive.

    ``single=True`` is the evaluation goal generator's ``--single_policy`` mode: no retreat,
    and a pull waits 1 step instead of 6 after releasing the tether. ``labels``: PHASE or CARROT
    (module docstring); the random draws are the same for both.
    """
    if labels not in ACTION_LABELS:
        raise ValueError(f"Block2D action labels must be one of {ACTION_LABELS}, got {labels!r}.")
    speed_scale = rng.uniform(1.0, 1.5)
    retreat_steps = 0 if single else int(rng.integers(*RETREAT_STEPS)) + 1
    base = side_target(scene, choice.side) - scene.bbox_centre
    if choice.kind == TIP:
        offset = np.array([base[0], scene.bbox_size[1] / 2]) * rng.uniform(1.05, 1.3)
    elif choice.kind == SIDE_ROTATE:
        offset = np.array([np.sign(base[0]) * side_rotate_reach(scene, rng), 0.0])
    else:
        offset = base * rng.uniform(1.2, 1.3)
    retreat_dir = offset + np.array([0.0, rng.uniform(0.0, abs(offset[0]))])

    if choice.kind == PUSH:
        steps = push_or_tip(
            scene,
            offset,
            -speed_scale * offset,
            int(rng.integers(5, 15)),
            retreat_dir,
            speed_scale,
            retreat_steps,
            labels,
        )
    elif choice.kind == TIP:
        tip_velocity = np.array([-speed_scale * offset[0], 0.0])
        retreat_dir[0], retreat_dir[1] = offset[0], retreat_dir[1] - offset[1]  # y offset removed
        steps = push_or_tip(
            scene, offset, tip_velocity, int(rng.integers(10, 15)), retreat_dir, speed_scale, retreat_steps, labels
        )
    elif choice.kind == PULL:
        tolerance = rng.uniform(0.03, 0.1) * world.EGO_SIZE
        wait = 1 if single else WAIT_STEPS
        steps = pull(
            scene, offset, tolerance, speed_scale, int(rng.integers(5, 15)), wait, retreat_dir, retreat_steps, labels
        )
    else:
        up_steps = int((max(scene.bbox_size) + rng.uniform(40, 60)) / (75 * speed_scale) / world.DT)
        steps = side_rotate(scene, offset, speed_scale, up_steps, retreat_dir, retreat_steps, labels)
    return Primitive(choice, steps, TIMEOUT_STEPS)


def side_rotate_reach(scene: Scene, rng: np.random.Generator) -> float:
    """Horizontal ego distance for a side-rotate: clear of the block's corner, inside tether reach."""
    w, h = scene.bbox_size
    low = (w + np.sqrt(2) * world.EGO_SIZE) / 2 + 2
    high = np.hypot((w + world.EGO_SIZE) / 2, (h + world.EGO_SIZE) / 2) - 2
    return rng.uniform(low, max(low, high))
