"""Block2D: a 2D block world with a tethering ego agent (pymunk), after PLATO's StackBlockEnv2D."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymunk
from gymnasium import spaces

from plato_lerobot import features as F
from plato_lerobot.worlds.base import PlayWorldEnv, Task
from plato_lerobot.worlds.block2d.constants import *  # noqa: F403  (the world's constants, importable from here too)
from plato_lerobot.worlds.block2d.constants import (
    ANGLE_TOLERANCE,
    AT_REST_SPEED,
    AT_REST_SPIN,
    BLOCK_COLLISION_TYPE,
    BLOCK_CORNER_RADIUS,
    BLOCK_FRICTION,
    BLOCK_MASS_RANGE,
    BLOCK_MAX_SPEED,
    BLOCK_SIZE_RANGE,
    DAMPING,
    EGO_COLLISION_TYPE,
    EGO_FRICTION,
    EGO_SIZE,
    EXTRA_EVAL_STEPS,
    GOAL_ATTEMPTS,
    GRAB_THRESHOLD,
    GRAVITY,
    KP,
    LEDGES,
    MAX_SPEED,
    MAX_START_ANGLE,
    POSITION_TOLERANCE,
    RECOIL_IMPULSE,
    RELEASED_BLOCK_MASS,
    SETTLE_STEPS,
    START_CELLS,
    SUBSTEP,
    SUBSTEPS,
    TETHER_MAX_FORCE,
    TETHER_REACH,
    WALL_FRICTION,
    WALL_RADIUS,
    WORLD_SIZE,
    box_corners,
    quad_gap,
    wrap_angle,
)
from plato_lerobot.worlds.registry import WORLDS
from plato_lerobot.worlds.tracking import TrackingThresholds, smooth_within_episodes, speed_within_episodes

_SPEC = WORLDS["block2d"]
AGENT_POS_NAMES = list(_SPEC.agent_pos_names)
ENVIRONMENT_STATE_NAMES = list(_SPEC.environment_state_names)
ACTION_NAMES = list(_SPEC.action_names)
VELOCITY_ACTION_NAMES = ["vx", "vy", "grab"]


TASKS = {
    "push_left": Task(("push_left",), "position", "Push the block to the left."),
    "push_right": Task(("push_right",), "position", "Push the block to the right."),
    "pull_left": Task(("pull_left",), "position", "Tether the block and pull it to the left."),
    "pull_right": Task(("pull_right",), "position", "Tether the block and pull it to the right."),
    "lift": Task(("lift",), "position", "Tether the block from above and lift it."),
    "tip": Task(("tip",), "angle", "Tip the block over."),
    "side_rotate": Task(
        ("left_side_rotate", "right_side_rotate"), "angle", "Tether the block from the side and rotate it."
    ),
}


@dataclass(frozen=True)
class StartState:
    """Everything a reset draws; rebuilding the world from it reproduces the start exactly."""

    ego_pos: tuple[float, float]
    block_pos: tuple[float, float]
    block_size: tuple[float, float]
    block_mass: float


def position_error(object_state: np.ndarray, goal: np.ndarray) -> float:
    return np.linalg.norm(object_state[0:2] - goal[0:2])


def angle_error(object_state: np.ndarray, goal: np.ndarray) -> float:
    return abs(wrap_angle(object_state[4] - goal[4]))


def is_success(task: Task, object_state: np.ndarray, goal: np.ndarray) -> bool:
    """Block centre within 15 px of the goal's, or block angle within 15 degrees."""
    if task.criterion == "position":
        return bool(position_error(object_state, goal) < POSITION_TOLERANCE)
    return bool(angle_error(object_state, goal) < ANGLE_TOLERANCE)


class Block2DEnv(PlayWorldEnv):
    """A square 2D world with ledges, one block and a kinematic ego that can tether the block.

    ## Description
    A 400x400 px box under gravity with three static ledges (left at y=250, right at y=150,
    middle at y=300). A red 40x40 kinematic "ego" moves freely (it passes through ledges) and
    can push the block or tie a rope (a pymunk slide joint) to it when close enough: the
    paper's "tether" action, which lets it pull, lift and rotate the block. Physics follow the
    released PLATO code (docs/reference.md, 'Block2D world'): 10 Hz control, 1/250 s pymunk substeps, damping
    0.75, block speed capped at 100 px/s.

    ## Action Space
    ``control="waypoint"`` (default, what datasets and policies use): ``Box(3)``
    ``(target_x, target_y, grab)``. The ego moves with ``v = clip((1.5, 5) * (target - pos),
    ±150 px/s)``; the tether is held while ``grab > 0.25``. ``control="velocity"`` (keyboard
    play): ``(vx, vy, grab)`` applied directly (px/s, clipped to ±150), tether while grab > 0.

    ## Observation Space
    ``Dict`` of float32 arrays:
    - ``agent_pos`` (5): ego x, y, vx, vy, tether on (0/1).
    - ``environment_state`` (8): block x, y, vx, vy, angle (wrapped to [-pi, pi)), angular
      velocity, width, height.
    - ``goal`` (8): the goal block state in task mode (same layout), zeros in free play.

    ``info["contact"]`` is the raw interaction bit (ego touches or tethers the block),
    ``info["is_success"]`` the task test at this step (False in free play).

    ## Success Criteria
    Position tasks (push_left/right, pull_left/right, lift): block centre within 15 px of the
    goal block centre. Angle tasks (tip, side_rotate): block angle within 15 degrees.

    ## Starting State
    Ego and block on two distinct cells of a 6x2 grid near the floor (ego on the higher one),
    block size uniform in [30, 60] x [30, 80] px, mass uniform in [5, 15] (``fixed_mass=True``:
    the released code's 10). The block settles for 3 s; starts with the block tilted by more
    than 18 degrees or a body outside the box are redrawn. In task mode starts with the ego
    touching the block, or the block still moving, are redrawn too (the released code kept
    them); the world then runs the task's scripted primitive once (no retreat) to make the goal,
    records its waypoint actions as ``goal_demo``, and rebuilds the exact start state. Goals
    already met at the start are redrawn, so doing nothing never succeeds.

    ## Episode Termination
    Task mode: terminated on success, truncated after ``len(goal_demo) + 50`` steps. Always:
    truncated (with ``info["blowup"] = True``) if the physics produce NaNs or a body escapes.
    Free play has no time limit of its own (``gym.make(..., max_episode_steps=N)`` adds one).

    ## Arguments
    - ``task``: one of ``TASKS`` (push_left, push_right, pull_left, pull_right, lift, tip,
      side_rotate) or None for free play.
    - ``control``: "waypoint" or "velocity".
    - ``fixed_mass``: use the released code's constant block mass.
    - ``render_mode``: "rgb_array" or "human"; ``render_size``: side of the rendered image.
    """

    WORLD_NAME = "block2d"
    TASKS = TASKS
    AGENT_POS_NAMES, ENVIRONMENT_STATE_NAMES, ACTION_NAMES = AGENT_POS_NAMES, ENVIRONMENT_STATE_NAMES, ACTION_NAMES
    POSITION_TOLERANCE, ANGLE_TOLERANCE = POSITION_TOLERANCE, ANGLE_TOLERANCE
    EXTRA_EVAL_STEPS, GOAL_ATTEMPTS = EXTRA_EVAL_STEPS, GOAL_ATTEMPTS
    # plato-segment --from-motion: the ego's flat faces touch the block only when the gap is ~0, and a still
    # block is touched as often as a moving one (docs/segmentation.md, 'Without a contact sensor').
    TRACKING = TrackingThresholds(window=3, near=1.5, speed=0.0)

    def __init__(
        self,
        task: str | None = None,
        control: str = "waypoint",
        fixed_mass: bool = False,
        render_mode: str | None = "rgb_array",
        render_size: int = 200,
    ):
        if task is not None and task not in TASKS:
            raise ValueError(f"Unknown Block2D task {task!r}; choose one of {sorted(TASKS)} or None for free play.")
        if control not in ("waypoint", "velocity"):
            raise ValueError(f"control must be 'waypoint' or 'velocity', got {control!r}.")
        self._check_render_mode(render_mode)
        self.control = control
        self.fixed_mass = fixed_mass
        if control == "waypoint":
            self.action_space = spaces.Box(
                np.array([0, 0, 0], np.float32), np.array([WORLD_SIZE, WORLD_SIZE, 1], np.float32), dtype=np.float32
            )
        else:
            self.action_space = spaces.Box(
                np.array([-MAX_SPEED, -MAX_SPEED, 0], np.float32),
                np.array([MAX_SPEED, MAX_SPEED, 1], np.float32),
                dtype=np.float32,
            )
        self.space: pymunk.Space | None = None
        self._window = None
        super().__init__(task, render_mode, render_size)

    @classmethod
    def display_name(cls) -> str:
        return "Block2D"

    # --- Physics setup -------------------------------------------------------------------
    def _build_world(self, start: StartState) -> None:
        """Create the space, walls, ledges, ego and block, then let the block settle."""
        space = pymunk.Space()
        space.gravity = GRAVITY
        space.damping = DAMPING
        s = WORLD_SIZE
        for a, b in [((0, 0), (s, 0)), ((s, 0), (s, s)), ((s, s), (0, s)), ((0, s), (0, 0)), *LEDGES]:
            wall = pymunk.Segment(space.static_body, a, b, WALL_RADIUS)
            wall.elasticity, wall.friction = 1.0, WALL_FRICTION
            space.add(wall)

        self.ego = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.ego.position = start.ego_pos
        self.ego_shape = pymunk.Poly.create_box(self.ego, (EGO_SIZE, EGO_SIZE))
        self.ego_shape.friction = EGO_FRICTION

        moment = pymunk.moment_for_box(start.block_mass, start.block_size)
        self.block = pymunk.Body(start.block_mass, moment)
        self.block.position = start.block_pos
        self.block_shape = pymunk.Poly.create_box(self.block, start.block_size, BLOCK_CORNER_RADIUS)
        self.block_shape.friction = BLOCK_FRICTION
        space.add(self.ego, self.ego_shape, self.block, self.block_shape)
        self.ego_shape.collision_type, self.block_shape.collision_type = EGO_COLLISION_TYPE, BLOCK_COLLISION_TYPE
        space.add_collision_handler(EGO_COLLISION_TYPE, BLOCK_COLLISION_TYPE).post_solve = self._on_ego_block_contact
        self._crush_impulse = None

        self.space = space
        self.tether: pymunk.SlideJoint | None = None
        self.block_size = np.asarray(start.block_size, np.float32)
        for _ in range(SETTLE_STEPS):
            self._simulate(np.zeros(2))

    def _draw_start(self) -> StartState:
        """The released start: two distinct grid cells, the higher one for the ego; random size and mass."""
        cells = self.np_random.choice(len(START_CELLS), size=2, replace=False)
        centres = [np.array(START_CELLS[c]) * 50.0 + (20.0, 40.0) for c in cells]
        ego, block = sorted(centres, key=lambda c: c[1], reverse=True)
        size = self.np_random.uniform(*BLOCK_SIZE_RANGE)
        mass = RELEASED_BLOCK_MASS if self.fixed_mass else float(self.np_random.uniform(*BLOCK_MASS_RANGE))
        return StartState(tuple(ego), tuple(block), tuple(float(x) for x in size), mass)

    def _start_is_valid(self) -> bool:
        """The settled block is upright enough and everything is inside."""
        return abs(self.block.angle) <= MAX_START_ANGLE and not self._escaped()

    def _at_rest(self) -> bool:
        """The block has stopped (the kinematic ego only moves when commanded)."""
        return self.block.velocity.length < AT_REST_SPEED and abs(self.block.angular_velocity) < AT_REST_SPIN

    # --- Stepping --------------------------------------------------------------------------
    def _simulate(self, velocity: np.ndarray) -> None:
        """Advance one env step (25 substeps) with the ego commanded at ``velocity``.

        This is the hot loop (2,500 substeps per simulated second), so it talks to pymunk as
        little as possible: the kinematic ego integrates exactly ``p += v * dt``, so its
        position is tracked here instead of being read back every substep.
        """
        vx, vy = float(velocity[0]), float(velocity[1])
        x, y = self.ego.position
        low, high = EGO_SIZE / 2 + 1.0, WORLD_SIZE - EGO_SIZE / 2 - 1.0
        self.ego.velocity = (vx, vy)
        block, max_speed_sq = self.block, BLOCK_MAX_SPEED**2
        for _ in range(SUBSTEPS):
            # Kinematic bodies ignore walls: project out outward motion within 1 px of the border.
            if (vx < 0 and x <= low) or (vx > 0 and x >= high) or (vy < 0 and y <= low) or (vy > 0 and y >= high):
                vx = 0.0 if (vx < 0 and x <= low) or (vx > 0 and x >= high) else vx
                vy = 0.0 if (vy < 0 and y <= low) or (vy > 0 and y >= high) else vy
                self.ego.velocity = (vx, vy)
            self.space.step(SUBSTEP)
            x, y = x + vx * SUBSTEP, y + vy * SUBSTEP
            if self._crush_impulse is not None:
                vx, vy = self._recoil(np.array([vx, vy]), self._crush_impulse)
                self._crush_impulse = None
                self.ego.velocity = (vx, vy)
            v = block.velocity
            speed_sq = v.x * v.x + v.y * v.y
            if speed_sq > max_speed_sq:  # the released code caps dynamic bodies every physics update
                block.velocity = v * (BLOCK_MAX_SPEED / speed_sq**0.5)

    def _on_ego_block_contact(self, arbiter, space, data) -> None:
        """pymunk post-solve callback (only while the ego touches the block): spot a crush."""
        if arbiter.total_impulse.length > RECOIL_IMPULSE:
            self._crush_impulse = np.array(arbiter.total_impulse)

    @staticmethod
    def _recoil(velocity: np.ndarray, impulse: np.ndarray) -> tuple[float, float]:
        """The released "too much force" guard: back off when the ego crushes the block.

        The commanded velocity is blended, 30 % old / 70 % with 1.5x its component along the
        contact impulse removed; it fires when the block is jammed against a wall.
        """
        n = impulse / np.linalg.norm(impulse)
        target = velocity - 1.5 * np.dot(velocity, n) * n
        vx, vy = 0.3 * velocity + 0.7 * target
        return float(vx), float(vy)

    def _apply_grab(self, grab: bool) -> None:
        """Tie the rope when asked and within reach; untie it on release."""
        if not grab:
            if self.tether is not None:
                self.space.remove(self.tether)
                self.tether = None
            return
        if self.tether is not None:
            return
        distance = (self.block.position - self.ego.position).length
        if distance <= TETHER_REACH * max(EGO_SIZE, float(self.block_size.max())):
            self.tether = pymunk.SlideJoint(self.ego, self.block, (0, 0), (0, 0), 0.5 * distance, distance)
            self.tether.max_force = TETHER_MAX_FORCE
            self.space.add(self.tether)

    def _action_to_command(self, action: np.ndarray) -> tuple[np.ndarray, bool]:
        """Waypoint P-law or raw velocity, both capped at ±150 px/s per axis."""
        if self.control == "waypoint":
            velocity = KP * (action[0:2] - np.asarray(self.ego.position))
            return np.clip(velocity, -MAX_SPEED, MAX_SPEED), bool(action[2] > GRAB_THRESHOLD)
        return np.clip(action[0:2], -MAX_SPEED, MAX_SPEED), bool(action[2] > 0)

    def action_names(self) -> list[str]:
        return ACTION_NAMES if self.control == "waypoint" else VELOCITY_ACTION_NAMES

    # --- Observation, contact, success -----------------------------------------------------
    def still_action(self) -> np.ndarray:
        """Doing nothing: a waypoint at the ego's own position, tether off."""
        return np.array([*self.ego.position, 0.0], np.float32)

    def agent_state(self) -> np.ndarray:
        p, v = self.ego.position, self.ego.velocity
        return np.array([p.x, p.y, v.x, v.y, float(self.tether is not None)], np.float32)

    def object_state(self) -> np.ndarray:
        b = self.block
        return np.array(
            [
                b.position.x,
                b.position.y,
                b.velocity.x,
                b.velocity.y,
                wrap_angle(b.angle),
                b.angular_velocity,
                *self.block_size,
            ],
            np.float32,
        )

    def in_contact(self) -> bool:
        """Raw interaction bit: the ego touches the block or holds it by the tether."""
        return self.tether is not None or bool(self.ego_shape.shapes_collide(self.block_shape).points)

    @classmethod
    def tracked_contact(
        cls, agent_state: np.ndarray, object_state: np.ndarray, actions: np.ndarray, offsets: np.ndarray, fps: float
    ) -> np.ndarray:
        """Contact without the sensor: the ego holds the tether (its own state), or its square comes within
        ``TRACKING.near`` px of the tracked block (rounded corners included), whose position is smoothed first."""
        limits = cls.TRACKING
        block_xy = smooth_within_episodes(object_state[:, 0:2], offsets, limits.window)
        ego = box_corners(agent_state[:, 0:2], np.full((len(agent_state), 2), EGO_SIZE), np.zeros(len(agent_state)))
        block = box_corners(block_xy, object_state[:, 6:8] + 2 * BLOCK_CORNER_RADIUS, object_state[:, 4])
        moving = speed_within_episodes(block_xy, offsets, limits.span, fps) >= limits.speed
        return (agent_state[:, 4] > 0.5) | ((quad_gap(ego, block) < limits.near) & moving)

    def _outside(self, obs: dict[str, np.ndarray]) -> bool:
        """Blow-up (besides NaN/inf, see the base): a body more than 10 px outside the box."""
        state = np.concatenate([obs[F.ENV_AGENT_POS], obs[F.ENV_ENVIRONMENT_STATE]])
        positions = state[[0, 1, 5, 6]]
        return bool(np.any(positions < -10.0) or np.any(positions > WORLD_SIZE + 10.0))

    def position_error(self, object_state: np.ndarray, goal: np.ndarray) -> float:
        return position_error(object_state, goal)

    def angle_error(self, object_state: np.ndarray, goal: np.ndarray) -> float:
        return angle_error(object_state, goal)

    def _apply_action(self, action: np.ndarray) -> None:
        velocity, grab = self._action_to_command(action)
        self._apply_grab(grab)
        self._simulate(velocity)

    def _is_built(self) -> bool:
        return self.space is not None

    # --- Rendering ---------------------------------------------------------------------------
    def _show_frame(self) -> None:
        if self.render_mode == "human":
            self.render()

    def render(self):
        """The world as an RGB image (``rgb_array``) or shown in a window (``human``).

        Before ``reset()`` (or after ``close()``) there is no block or ego yet, so this draws the
        empty world: same shape, the ledges only, and nothing built or seeded behind the
        caller's back. ``gym.make`` keeps gymnasium's own rule on top (``ResetNeeded`` unless
        ``disable_render_order_enforcing=True``); the unwrapped env, which ``plato-record --video``
        asks for its frame shape before the first episode, answers.
        """
        image = self._render_rgb()
        if self.render_mode == "human":
            self._show(image)
            return None
        return image

    def _render_rgb(self) -> np.ndarray:
        from PIL import Image, ImageDraw

        scale = self.render_size / WORLD_SIZE
        flip = lambda p: (p[0] * scale, (WORLD_SIZE - p[1]) * scale)  # noqa: E731  (pymunk y points up)
        image = Image.new("RGB", (self.render_size, self.render_size), (240, 240, 240))
        draw = ImageDraw.Draw(image)
        width = max(1, round(2 * WALL_RADIUS * scale))
        for a, b in LEDGES:
            draw.line([flip(a), flip(b)], fill=(60, 60, 60), width=width)
        if self.space is None:  # not reset yet, or closed: the empty world
            return np.asarray(image)
        if self.task_spec is not None:
            goal_corners = box_corners(self.goal[0:2], self.block_size, self.goal[4])
            draw.polygon([flip(c) for c in goal_corners], outline=(40, 160, 40), width=width)
        draw.polygon(
            [flip(c) for c in box_corners(self.block.position, self.block_size, self.block.angle)], fill=(70, 110, 200)
        )
        draw.polygon([flip(c) for c in box_corners(self.ego.position, (EGO_SIZE, EGO_SIZE), 0.0)], fill=(210, 50, 50))
        if self.tether is not None:
            draw.line([flip(self.ego.position), flip(self.block.position)], fill=(20, 20, 20), width=width)
        return np.asarray(image)

    def _show(self, image: np.ndarray) -> None:
        import pygame

        if self._window is None:
            pygame.init()
            self._window = pygame.display.set_mode(image.shape[1::-1])
            pygame.display.set_caption("Block2D")
        self._window.blit(pygame.surfarray.make_surface(image.swapaxes(0, 1)), (0, 0))
        pygame.event.pump()
        pygame.display.flip()

    def close(self):
        if self._window is not None:
            import pygame

            pygame.display.quit()
            self._window = None
        self._release_world()

    def _release_world(self) -> None:
        self.space = self.ego = self.ego_shape = self.block = self.block_shape = self.tether = None
