"""The base of every play world: the gymnasium API, tasks and success, goal generation, blow-ups, cleanup.

A world (``Block2DEnv``, ``PandaTabletopEnv``) derives from :class:`PlayWorldEnv` and fills in
the hooks below; everything else is here, written once (docs/adding_a_world.md):

- ``_build_world(start)``: build the physics from a start and let it settle (deterministic);
- ``_draw_start()``: draw a start from ``self.np_random``; ``_start_is_valid()``: keep it or redraw;
- ``_at_rest()``: nothing in the scene moves (a task start must wait for the policy's first action);
- ``agent_state()``, ``object_state()``: the robot and object state vectors;
- ``in_contact()``: the raw interaction bit;
- ``_apply_action(action)``: advance one env step toward a (checked) action;
- ``still_action()``: the action that holds the robot where it is (doing nothing);
- ``_outside(obs)``: the world-specific half of the blow-up test (the base checks NaN / inf);
- ``position_error`` / ``angle_error``: what the success test compares with its tolerances;
- ``_snapshot`` / ``_restore`` / ``_discard``: how goal generation puts the start back;
- ``_is_built()``, ``_release_world()``, ``_show_frame()``.

The world's feature names come from its registry entry (``plato_lerobot.worlds.registry``); the
observation and the empty goal are sized from them.
"""

from __future__ import annotations

import atexit
import gc
import weakref
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from plato_lerobot import features as F


@dataclass(frozen=True)
class Task:
    """An evaluation task: the goal is made by one primitive named in ``primitive_names``."""

    primitive_names: tuple[str, ...]
    criterion: str  # "position" or "angle" (the world's tolerances); a world may add its own
    description: str  # natural-language goal, LeRobot's `task_description`
    tolerance: float | None = None  # this task's own tolerance (None: the world's for the criterion)


def play_observation_space(agent_dim: int, object_dim: int) -> spaces.Dict:
    """The observation every world returns: robot state, object state and a goal object state."""
    limit = np.float32(np.finfo(np.float32).max)
    box = lambda n: spaces.Box(-limit, limit, shape=(n,), dtype=np.float32)  # noqa: E731
    return spaces.Dict(
        {F.ENV_AGENT_POS: box(agent_dim), F.ENV_ENVIRONMENT_STATE: box(object_dim), F.ENV_GOAL: box(object_dim)}
    )


class PlayWorldEnv(gym.Env):
    """A play world: free play (``task=None``) or one evaluation task with a generated goal."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": F.FPS}
    WORLD_NAME = ""
    TASKS: dict[str, Task] = {}
    AGENT_POS_NAMES: list[str] = []
    ENVIRONMENT_STATE_NAMES: list[str] = []
    ACTION_NAMES: list[str] = []
    POSITION_TOLERANCE = 0.0
    ANGLE_TOLERANCE = 0.0
    EXTRA_EVAL_STEPS = 50  # a task episode is truncated at len(goal_demo) + this
    GOAL_ATTEMPTS = 100  # starts tried before goal generation gives up
    GOAL_DEMO_STOPS_ON_BLOWUP = False  # stop running the goal's primitive as soon as the physics blow up

    def __init__(self, task: str | None = None, render_mode: str | None = "rgb_array", render_size: int = 200):
        self.task = task  # LeRobot reads `task` / `task_description` from the env
        self.task_spec = self.TASKS[task] if task else None
        self.render_mode = render_mode
        self.render_size = render_size
        self.observation_space = play_observation_space(len(self.AGENT_POS_NAMES), len(self.ENVIRONMENT_STATE_NAMES))
        self.goal = self._no_goal()
        self.goal_demo = self._no_demo()
        self.max_steps: int | None = None
        _LIVE_ENVS.add(self)

    def _check_task_and_render_mode(self, task: str | None, render_mode: str | None) -> None:
        if task is not None and task not in self.TASKS:
            raise ValueError(
                f"Unknown {self.display_name()} task {task!r}; choose one of {sorted(self.TASKS)} or None for free play."
            )
        self._check_render_mode(render_mode)

    def _check_render_mode(self, render_mode: str | None) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}."
            )

    @classmethod
    def display_name(cls) -> str:
        return cls.__name__

    @property
    def task_description(self) -> str:
        return self.task_spec.description if self.task_spec else "Free play."

    def _no_goal(self) -> np.ndarray:
        return np.zeros(len(self.ENVIRONMENT_STATE_NAMES), np.float32)

    def _no_demo(self) -> np.ndarray:
        return np.zeros((0, len(self.ACTION_NAMES)), np.float32)

    # --- Hooks a world fills in ------------------------------------------------------------
    def _build_world(self, start) -> None:
        raise NotImplementedError

    def _draw_start(self):
        raise NotImplementedError

    def _start_is_valid(self) -> bool:
        raise NotImplementedError

    def agent_state(self) -> np.ndarray:
        raise NotImplementedError

    def object_state(self) -> np.ndarray:
        raise NotImplementedError

    def _at_rest(self) -> bool:
        raise NotImplementedError

    def in_contact(self) -> bool:
        raise NotImplementedError

    @classmethod
    def tracked_contact(
        cls, agent_state: np.ndarray, object_state: np.ndarray, actions: np.ndarray, offsets: np.ndarray, fps: float
    ) -> np.ndarray:
        """``in_contact`` over a whole recording from what a robot without a contact sensor has: its own state,
        its commands (the recorded actions) and the tracked object state (``plato-segment --from-motion``;
        ``worlds/tracking.py``): (N,) bools for (N, d) arrays and episode ``offsets``."""
        raise NotImplementedError

    def _apply_action(self, action: np.ndarray) -> None:
        raise NotImplementedError

    def still_action(self) -> np.ndarray:
        raise NotImplementedError

    def _outside(self, obs: dict[str, np.ndarray]) -> bool:
        raise NotImplementedError

    def position_error(self, object_state: np.ndarray, goal: np.ndarray) -> float:
        raise NotImplementedError

    def angle_error(self, object_state: np.ndarray, goal: np.ndarray) -> float:
        raise NotImplementedError

    def primitive_library(self):
        """The world's scripted primitives (its registry entry's), used to make goals."""
        from plato_lerobot.worlds.registry import primitive_library

        return primitive_library(self.WORLD_NAME)

    def _snapshot(self, start):
        """Something ``_restore`` puts the drawn start back from (default: the start itself, rebuilt)."""
        return start

    def _restore(self, snapshot) -> None:
        self._build_world(snapshot)

    def _discard(self, snapshot) -> None:
        """Forget a snapshot that will not be restored."""

    def _is_built(self) -> bool:
        raise NotImplementedError

    def _release_world(self) -> None:
        """Free the physics (also called at interpreter exit for every live world)."""

    def _show_frame(self) -> None:
        """Called after every reset and step (a world with its own window draws it here)."""

    # --- Starts, success, blow-ups -----------------------------------------------------------
    def _draw_valid_start(self):
        """Draw starts until one passes ``_start_is_valid``; the world is left built from it."""
        while True:
            start = self._draw_start()
            self._build_world(start)
            if self._start_is_valid():
                return start

    def _draw_task_start(self):
        """A valid start that only an action can change: the robot touches no object and nothing moves.

        Doing nothing must never solve a task. A start with the robot resting on the object, or with
        the object still moving, can drift to the goal on its own: the released Block2D reset checked
        only the block's tilt and the box, and 1-7 % of its starts had the ego touching the block.
        Free play keeps the released starts (``_draw_valid_start``); only task episodes redraw.
        """
        while True:
            start = self._draw_valid_start()
            if not self.in_contact() and self._at_rest():
                return start

    def is_success(self, object_state: np.ndarray, goal: np.ndarray) -> bool:
        """The task test: the world's position or angle error under its tolerance (or the task's own)."""
        if self.task_spec.criterion == "position":
            return bool(self.position_error(object_state, goal) < (self.task_spec.tolerance or self.POSITION_TOLERANCE))
        return bool(self.angle_error(object_state, goal) < (self.task_spec.tolerance or self.ANGLE_TOLERANCE))

    def _get_obs(self) -> dict[str, np.ndarray]:
        return {
            F.ENV_AGENT_POS: self.agent_state(),
            F.ENV_ENVIRONMENT_STATE: self.object_state(),
            F.ENV_GOAL: self.goal.copy(),
        }

    def _escaped(self, obs: dict[str, np.ndarray] | None = None) -> bool:
        """Physics blow-up: NaN/inf state, or the world's own test (a body outside the world)."""
        obs = obs or self._get_obs()
        state = np.concatenate([obs[F.ENV_AGENT_POS], obs[F.ENV_ENVIRONMENT_STATE]])
        if not np.all(np.isfinite(state)):
            return True
        return self._outside(obs)

    def _get_info(self) -> dict:
        success = self.task_spec is not None and self.is_success(self.object_state(), self.goal)
        return {F.INFO_CONTACT: self.in_contact(), F.INFO_IS_SUCCESS: success, F.INFO_BLOWUP: False}

    def _check_action(self, action) -> np.ndarray:
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape:
            raise ValueError(
                f"{self.display_name()} expects an action of shape {self.action_space.shape} = "
                f"{self.action_names()}, got shape {action.shape}."
            )
        if not np.all(np.isfinite(action)):
            raise ValueError(f"{self.display_name()} action contains NaN or inf: {action}. Check the policy's output.")
        return action

    def action_names(self) -> list[str]:
        return self.ACTION_NAMES

    # --- Goal generation (task mode) ---------------------------------------------------------
    def _make_task_episode(self) -> None:
        """Draw a start, make the goal with one scripted primitive, and restore the exact start."""
        primitives = self.primitive_library()
        for _ in range(self.GOAL_ATTEMPTS):
            start = self._draw_task_start()
            snapshot = self._snapshot(start)
            scene = primitives.Scene.from_obs(self._get_obs())
            choices = [c for c in primitives.feasible_choices(scene) if c.name in self.task_spec.primitive_names]
            if not choices:
                self._discard(snapshot)
                continue
            choice = choices[self.np_random.integers(len(choices))]
            demo = self._run_primitive(primitives.make_primitive(scene, choice, self.np_random, single=True))
            escaped = self._escaped()
            goal = self.object_state()
            self._restore(snapshot)  # also after a blow-up: the next draw starts from the same state
            if not escaped and len(demo) and not self.is_success(self.object_state(), goal):
                self.goal, self.goal_demo = goal, demo
                self.max_steps = len(demo) + self.EXTRA_EVAL_STEPS
                return
        raise RuntimeError(f"Could not make a non-trivial {self.task!r} goal in {self.GOAL_ATTEMPTS} starts.")

    def _run_primitive(self, primitive) -> np.ndarray:
        """Run one primitive from the current state; its waypoint actions (the goal demo)."""
        actions = []
        scene = self.primitive_library().Scene
        while (action := primitive.act(scene.from_obs(self._get_obs()))) is not None:
            actions.append(action)
            self._apply_action(action)
            if self.GOAL_DEMO_STOPS_ON_BLOWUP and self._escaped():
                break
        return np.array(actions, np.float32).reshape(-1, len(self.ACTION_NAMES))

    # --- gymnasium API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.steps = 0
        if self.task_spec is None:
            self._draw_valid_start()
            self.goal = self._no_goal()
            self.goal_demo, self.max_steps = self._no_demo(), None
        else:
            self._make_task_episode()
        self._show_frame()
        return self._get_obs(), self._get_info()

    def step(self, action):
        if not self._is_built():
            raise RuntimeError("Call reset() before step().")
        self._apply_action(self._check_action(action))
        self.steps += 1
        obs = self._get_obs()
        blowup = self._escaped(obs)
        if blowup:
            obs = {k: np.nan_to_num(v, nan=0.0, posinf=0.0, neginf=0.0) for k, v in obs.items()}
        success = not blowup and self.task_spec is not None and self.is_success(obs[F.ENV_ENVIRONMENT_STATE], self.goal)
        info = {F.INFO_CONTACT: self.in_contact(), F.INFO_IS_SUCCESS: success, F.INFO_BLOWUP: blowup}
        truncated = blowup or (self.max_steps is not None and self.steps >= self.max_steps)
        self._show_frame()
        return obs, 0.0, success, truncated, info

    def close(self):
        self._release_world()


_LIVE_ENVS: weakref.WeakSet[PlayWorldEnv] = weakref.WeakSet()


@atexit.register
def _release_worlds_before_shutdown() -> None:
    """Free every live world's physics while its engine is still importable.

    pymunk's ffi finalisers and pybullet's ``BulletClient.__del__`` both fail once the interpreter
    has started tearing modules down.
    """
    for env in list(_LIVE_ENVS):
        env._release_world()
    gc.collect()
