"""What plays in a recording: the world (rendering only when something looks) and its player (scripted, keyboard, or a task's goal demos)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from plato_lerobot import features as F
from plato_lerobot.play.primitive import Player
from plato_lerobot.worlds import WORLDS  # importing the package registers the gym ids

VIDEO_KEY = "observation.image"


VIDEO_SIZE = 96  # px of --video frames


KEYBOARD_VIEW_SIZE = 400  # px of the window keyboard play is shown in


def make_world(
    world: str, video: bool = False, keyboard: bool = False, task: str | None = None, world_kwargs: dict | None = None
) -> gym.Env:
    """The world to record in, rendering only when something looks at the frames.

    Keyboard play shows them in a 400 px window (as ``plato-teleop``; with ``--video`` that is also the
    stored size), ``--video`` alone stores 96 px frames; otherwise nothing is drawn, which makes the 3D
    worlds' resets twice as fast. ``world_kwargs``: the world's own constructor arguments
    (``yaw_range`` of Mug3D-Platforms).
    """
    if world not in WORLDS:
        raise ValueError(f"Unknown world {world!r}; choose one of {sorted(WORLDS)}.")
    if keyboard or video:
        kwargs = {"render_mode": "rgb_array", "render_size": KEYBOARD_VIEW_SIZE if keyboard else VIDEO_SIZE}
    else:
        kwargs = {"render_mode": None}
    if task is not None:
        kwargs["task"] = task
    return gym.make(WORLDS[world].gym_id, disable_env_checker=True, **kwargs, **(world_kwargs or {})).unwrapped


def dataset_features(env: gym.Env, video: bool) -> dict:
    """LeRobot features of a raw play dataset, named after the world's state layout."""
    features = {
        F.OBS_STATE: F.vector_feature(env.AGENT_POS_NAMES),
        F.OBS_ENV_STATE: F.vector_feature(env.ENVIRONMENT_STATE_NAMES),
        F.ACTION: F.vector_feature(env.ACTION_NAMES),
        F.CONTACT: F.scalar_feature("bool"),
    }
    if video:
        image = env.render()
        features[VIDEO_KEY] = {"dtype": "video", "shape": image.shape, "names": ["height", "width", "channels"]}
    return features


class GoalDemoReplay:
    """Replays the goal demo of a task episode: the oracle data of the evaluation's own goals.

    The world (in task mode) draws a start, makes the goal with one scripted primitive and keeps
    its waypoints in ``goal_demo``; replaying them from the restored start reaches the goal.
    Training on such episodes separates what play data lacks from what a model cannot learn.
    """

    def __init__(self, env: gym.Env):
        self.env, self.remaining = env, []

    @property
    def task(self) -> str:
        return self.env.task

    def reset(self, obs: dict) -> None:
        self.remaining = list(self.env.goal_demo)

    def act(self, obs: dict) -> np.ndarray | None:
        return self.remaining.pop(0) if self.remaining else None


class GoalDemoWorlds:
    """One task-mode world per task; episode ``i`` plays task ``i mod n`` (all tasks, in turn)."""

    def __init__(self, world: str, video: bool, world_kwargs: dict | None = None):
        self.world, self.video, self.world_kwargs = world, video, world_kwargs
        self.tasks = sorted(WORLDS[world].tasks())
        self.envs: dict[str, gym.Env] = {}

    def for_episode(self, episode: int) -> gym.Env:
        task = self.tasks[episode % len(self.tasks)]
        if task not in self.envs:
            self.envs[task] = make_world(self.world, self.video, task=task, world_kwargs=self.world_kwargs)
        return self.envs[task]

    def close(self) -> None:
        for env in self.envs.values():
            env.close()


def make_player(
    source: str,
    world: str,
    env: gym.Env,
    rng: np.random.Generator,
    action_labels: str | None = None,
    kind_weights: dict[str, float] | None = None,
) -> Player:
    """The player of ``source``: the world's scripted demonstrator, its keyboard player, or its tasks' goal demos."""
    if source == "goal-demos":
        return GoalDemoReplay(env)
    if source == "scripted":
        from plato_lerobot.play.demonstrator import ScriptedPlay

        return ScriptedPlay(world, rng, action_labels=action_labels, kind_weights=kind_weights)
    from plato_lerobot.play.keyboard import make_keyboard_player

    return make_keyboard_player(world, env)
