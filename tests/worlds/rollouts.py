"""Rollout helpers shared by the world tests."""

from __future__ import annotations

import numpy as np

from plato_lerobot import features as F


def idle_succeeds(env, seed: int, expected_goal: np.ndarray) -> bool:
    """Reset ``env`` to ``seed`` (checking it draws ``expected_goal``), do nothing until the episode ends.

    Doing nothing must never count as success: it shows a task's goal is not its start.
    """
    obs, _ = env.reset(seed=seed)
    np.testing.assert_array_equal(obs[F.ENV_GOAL], expected_goal)
    terminated = truncated = False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(env.unwrapped.still_action())
    return bool(info[F.INFO_IS_SUCCESS])


def replay(env, demo) -> tuple[dict, dict]:
    """Step ``env`` through the waypoints ``demo`` until the episode ends; the last observation and info."""
    obs, info = {}, {}
    for action in demo:
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    return obs, info
