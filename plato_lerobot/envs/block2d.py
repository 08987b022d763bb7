"""Block2D: a 2D block world with a tethering ego agent (pymunk), after PLATO's StackBlockEnv2D."""

from __future__ import annotations

import atexit
import gc
import weakref
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import pymunk
from gymnasium import spaces

from plato_lerobot import features as F
from plato_lerobot.envs import play_observation_space
from plato_lerobot.play import block2d_primitives as primitives

# --- World constants (docs/reference.md, 'Block2D world') --------------------------------
WORLD_SIZE = 400.0  # px, square box
GRAVITY = (0.0, -100.0)  # px/s^2
DAMPING = 0.75  # fraction of velocity kept per second
DT = 0.1  # s, one env step (10 Hz)
SUBSTEP = 1.0 / 250.0  # s, pymunk step
SUBSTEPS = round(DT / SUBSTEP)
WALL_RADIUS = 3.0
WALL_FRICTION = 0.4
LEDGES = (((0.0, 250.0), (100.0, 250.0)), ((300.0, 150.0), (400.0, 150.0)), ((200.0, 300.0), (300.0, 300.0)))
EGO_SIZE = 40.0
EGO_FRICTION = 0.2
BLOCK_FRICTION = 0.2
BLOCK_CORNER_RADIUS = 3.0
BLOCK_SIZE_RANGE = ((30.0, 30.0), (60.0, 80.0))  # (w, h) lower, upper
BLOCK_MASS_RANGE = (5.0, 15.0)  # randomised as the paper states; documented choice around the code's 10
RELEASED_BLOCK_MASS = 10.0
BLOCK_MAX_SPEED = 100.0  # px/s, the released code clips dynamic bodies every physics update
SETTLE_STEPS = 30  # env steps of settling at reset
MAX_START_ANGLE = np.pi / 10
# Start cells: 6 x 2 grid of 50 px cells near the bottom, centre = cell * 50 + (20, 40).
START_CELLS = [(i, j) for i in range(6) for j in range(2)]
# Control (docs/reference.md, 'Waypoint actions and the P-law').
KP = np.array([1.5, 5.0])
MAX_SPEED = 150.0  # px/s per axis
GRAB_THRESHOLD = 0.25
TETHER_REACH = 1.5  # x max(ego size, block size)
TETHER_MAX_FORCE = 10_000.0
RECOIL_IMPULSE = 50_000.0  # "too much force" guard on the ego
EGO_COLLISION_TYPE, BLOCK_COLLISION_TYPE = 1, 2
# Evaluation (docs/reference.md, 'Evaluation').
POSITION_TOLERANCE = 15.0  # px
ANGLE_TOLERANCE = np.deg2rad(15.0)
EXTRA_EVAL_STEPS = 50
GOAL_ATTEMPTS = 200

AGENT_POS_NAMES = ["x", "y", "vx", "vy", "grab"]
ENVIRONMENT_STATE_NAMES = ["x", "y", "vx", "vy", "angle", "angular_velocity", "width", "height"]
ACTION_NAMES = ["target_x", "target_y", "grab"]
VELOCITY_ACTION_NAMES = ["vx", "vy", "grab"]


@dataclass(frozen=True)
class Task:
    """An evaluation task: the goal is made by one primitive named in ``primitive_names``."""

    primitive_names: tuple[str, ...]
    criterion: str  # "position" (15 px) or "angle" (15 degrees)
    description: str  # natural-language goal, LeRobot's `task_description`


TASKS = {
    "push_left": Task(("push_left",), "position", "Push the block to the left."),
    "push_right": Task(("push_right",), "position", "Push the block to the right."),
    "pull_left": Task(("pull_left",), "position", "Tether the block and pull it to the left."),
    "pull_right": Task(("pull_right",), "position", "Tether the block and pull it to the right."),
    "lift": Task(("lift",), "position", "Tether the block from above and lift it."),
    "tip": Task(("tip",), "angle", "Tip the block over."),
    "side_rotate": Task(("left_side_rotate", "right_side_rotate"), "angle", "Tether the block from the side and rotate it."),
}


@dataclass(frozen=True)
class StartState:
    """Everything a reset draws; rebuilding the world from it reproduces the start exactly."""

    ego_pos: tuple[float, float]
    block_pos: tuple[float, float]
    block_size: tuple[float, float]
    block_mass: float


def wrap_angle(angle):
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def rotated_box_bounds(pos, size, angle) -> np.ndarray:
    """Axis-aligned (left, right, bottom, top) bounds of a box of ``size`` rotated by ``angle``."""
    c, s = abs(np.cos(angle)), abs(np.sin(angle))
    half_w = (size[0] * c + size[1] * s) / 2
    half_h = (size[0] * s + size[1] * c) / 2
    return np.array([pos[0] - half_w, pos[0] + half_w, pos[1] - half_h, pos[1] + half_h], dtype=np.float64)


def is_success(task: Task, object_state: np.ndarray, goal: np.ndarray) -> bool:
    """Block centre within 15 px of the goal's, or block angle within 15 degrees."""
    if task.criterion == "position":
        return bool(np.linalg.norm(object_state[0:2] - goal[0:2]) < POSITION_TOLERANCE)
    return bool(abs(wrap_angle(object_state[4] - goal[4])) < ANGLE_TOLERANCE)


class Block2DEnv(gym.Env):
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
    than 18 degrees or a body outside the box are redrawn. In task mode the world then runs
    the task's scripted primitive once (no retreat) to make the goal, records its waypoint
    actions as ``goal_demo``, and rebuilds the exact start state. Goals already met at the
    start are redrawn, so doing nothing never succeeds.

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

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": F.FPS}
    TASKS = TASKS
    AGENT_POS_NAMES, ENVIRONMENT_STATE_NAMES, ACTION_NAMES = AGENT_POS_NAMES, ENVIRONMENT_STATE_NAMES, ACTION_NAMES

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
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}.")
        self.task = task  # LeRobot reads `task` / `task_description` from the env
        self.task_spec = TASKS[task] if task else None
        self.control = control
        self.fixed_mass = fixed_mass
        self.render_mode = render_mode
        self.render_size = render_size

        self.observation_space = play_observation_space(len(AGENT_POS_NAMES), len(ENVIRONMENT_STATE_NAMES))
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
        self.goal = np.zeros(len(ENVIRONMENT_STATE_NAMES), np.float32)
        self.goal_demo = np.zeros((0, 3), np.float32)
        self.max_steps: int | None = None
        self.space: pymunk.Space | None = None
        self._window = None
        _LIVE_ENVS.add(self)

    @property
    def task_description(self) -> str:
        return self.task_spec.description if self.task_spec else "Free play."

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

    def _draw_valid_start(self) -> StartState:
        """Draw starts until the settled block is upright enough and everything is inside."""
        while True:
            start = self._draw_start()
            self._build_world(start)
            if abs(self.block.angle) <= MAX_START_ANGLE and not self._escaped():
                return start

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

    def _check_action(self, action) -> np.ndarray:
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape:
            names = ACTION_NAMES if self.control == "waypoint" else VELOCITY_ACTION_NAMES
            raise ValueError(f"Block2D expects an action of shape (3,) = {names}, got shape {action.shape}.")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"Block2D action contains NaN or inf: {action}. Check the policy's output.")
        return action

    # --- Observation, contact, success -----------------------------------------------------
    def agent_state(self) -> np.ndarray:
        p, v = self.ego.position, self.ego.velocity
        return np.array([p.x, p.y, v.x, v.y, float(self.tether is not None)], np.float32)

    def object_state(self) -> np.ndarray:
        b = self.block
        return np.array(
            [b.position.x, b.position.y, b.velocity.x, b.velocity.y, wrap_angle(b.angle), b.angular_velocity, *self.block_size],
            np.float32,
        )

    def _get_obs(self) -> dict[str, np.ndarray]:
        return {F.ENV_AGENT_POS: self.agent_state(), F.ENV_ENVIRONMENT_STATE: self.object_state(), F.ENV_GOAL: self.goal.copy()}

    def in_contact(self) -> bool:
        """Raw interaction bit: the ego touches the block or holds it by the tether."""
        return self.tether is not None or bool(self.ego_shape.shapes_collide(self.block_shape).points)

    def _escaped(self, obs: dict[str, np.ndarray] | None = None) -> bool:
        """Physics blow-up: NaN/inf state or a body more than 10 px outside the box."""
        obs = obs or self._get_obs()
        state = np.concatenate([obs[F.ENV_AGENT_POS], obs[F.ENV_ENVIRONMENT_STATE]])
        if not np.all(np.isfinite(state)):
            return True
        positions = state[[0, 1, 5, 6]]
        return bool(np.any(positions < -10.0) or np.any(positions > WORLD_SIZE + 10.0))

    def _get_info(self) -> dict:
        success = self.task_spec is not None and is_success(self.task_spec, self.object_state(), self.goal)
        return {F.INFO_CONTACT: self.in_contact(), F.INFO_IS_SUCCESS: success, F.INFO_BLOWUP: False}

    # --- Goal generation (task mode) ---------------------------------------------------------
    def _make_task_episode(self) -> None:
        """Draw a start, make the goal with one scripted primitive, and restore the start."""
        for _ in range(GOAL_ATTEMPTS):
            start = self._draw_valid_start()
            scene = primitives.Scene.from_obs(self._get_obs())
            choices = [c for c in primitives.feasible_choices(scene) if c.name in self.task_spec.primitive_names]
            if not choices:
                continue
            choice = choices[self.np_random.integers(len(choices))]
            demo = self._run_primitive(primitives.make_primitive(scene, choice, self.np_random, single=True))
            if self._escaped():
                continue
            goal = self.object_state()
            self._build_world(start)
            if not is_success(self.task_spec, self.object_state(), goal):
                self.goal, self.goal_demo = goal, demo
                self.max_steps = len(demo) + EXTRA_EVAL_STEPS
                return
        raise RuntimeError(f"Could not make a non-trivial {self.task!r} goal in {GOAL_ATTEMPTS} starts.")

    def _run_primitive(self, primitive: primitives.Primitive) -> np.ndarray:
        actions = []
        while (action := primitive.act(primitives.Scene.from_obs(self._get_obs()))) is not None:
            actions.append(action)
            self._advance(action)
        return np.array(actions, np.float32).reshape(-1, 3)

    # --- gymnasium API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.steps = 0
        if self.task_spec is None:
            self._draw_valid_start()
            self.goal = np.zeros(len(ENVIRONMENT_STATE_NAMES), np.float32)
            self.goal_demo, self.max_steps = np.zeros((0, 3), np.float32), None
        else:
            self._make_task_episode()
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), self._get_info()

    def _advance(self, action: np.ndarray) -> None:
        velocity, grab = self._action_to_command(action)
        self._apply_grab(grab)
        self._simulate(velocity)

    def step(self, action):
        if self.space is None:
            raise RuntimeError("Call reset() before step().")
        self._advance(self._check_action(action))
        self.steps += 1
        obs = self._get_obs()
        blowup = self._escaped(obs)
        if blowup:
            obs = {k: np.nan_to_num(v, posinf=0.0, neginf=0.0) for k, v in obs.items()}
        success = not blowup and self.task_spec is not None and is_success(self.task_spec, obs[F.ENV_ENVIRONMENT_STATE], self.goal)
        info = {F.INFO_CONTACT: self.in_contact(), F.INFO_IS_SUCCESS: success, F.INFO_BLOWUP: blowup}
        truncated = blowup or (self.max_steps is not None and self.steps >= self.max_steps)
        if self.render_mode == "human":
            self.render()
        return obs, 0.0, success, truncated, info

    # --- Rendering ---------------------------------------------------------------------------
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
            goal_corners = _box_corners(self.goal[0:2], self.block_size, self.goal[4])
            draw.polygon([flip(c) for c in goal_corners], outline=(40, 160, 40), width=width)
        draw.polygon([flip(c) for c in _box_corners(self.block.position, self.block_size, self.block.angle)], fill=(70, 110, 200))
        draw.polygon([flip(c) for c in _box_corners(self.ego.position, (EGO_SIZE, EGO_SIZE), 0.0)], fill=(210, 50, 50))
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


_LIVE_ENVS: weakref.WeakSet[Block2DEnv] = weakref.WeakSet()


@atexit.register
def _release_worlds_before_shutdown() -> None:
    """Free pymunk spaces while pymunk is still importable (its ffi finalisers fail at shutdown)."""
    for env in list(_LIVE_ENVS):
        env._release_world()
    gc.collect()


def _box_corners(pos, size, angle) -> np.ndarray:
    half = np.asarray(size, dtype=float) / 2
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * half
    c, s = np.cos(angle), np.sin(angle)
    return corners @ np.array([[c, s], [-s, c]]) + np.asarray(pos, dtype=float)
