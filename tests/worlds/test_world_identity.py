"""Same seeds, same worlds: digests of goal demos, their replays and scripted play, recorded before a refactor of the worlds.

The values below were computed with the code at 7b2369e (before the world base, the registry and the
Panda split) by exactly these functions; a change that moves world code must keep them. The full
check (every parquet column of same-seed ``plato-record`` datasets, every goal demo) is
``benchmarks/world_identity.py``.
"""

from __future__ import annotations

import hashlib

import gymnasium as gym
import numpy as np
import pytest

import plato_lerobot  # noqa: F401  (registers the gym ids)
from plato_lerobot.play.demonstrator import ScriptedPlay
from plato_lerobot.worlds import WORLDS

# A tuple holds the digest computed on the Intel Xeon machines the worlds were built on, then the ones AMD EPYC
# machines compute for the same code (pybullet compiled on each): first one without AVX-512, then, where it
# differs again, one with it (numpy's and OpenBLAS's kernels are chosen by the CPU). Contact physics amplifies
# the last bits of floating-point arithmetic, so some rollouts differ between machine kinds (docs/benchmark.md,
# "Reproducing a table"). A code change gives a digest that is none of them.
GOAL_DIGESTS = {  # (world, task) at seed 0 -> sha256 prefix of goal demo, reset obs and every replayed step
    ("block2d", "push_left"): "0ae1e9e644177568",
    ("block2d", "push_right"): ("dacb026cd46a1f93", "77dff94f831c4a1a"),
    ("block2d", "pull_left"): ("4390d9c96224e0cf", "ab3cc72cc9224659"),
    ("block2d", "pull_right"): "5f3f03642055b4fa",
    ("block2d", "lift"): "da34da2a20235d7c",
    ("block2d", "tip"): "7452d7ddf66e8f48",
    ("block2d", "side_rotate"): ("d56981b80fcd31dc", "6adaad5545489cdd"),
    ("block3d_flat", "rotate_pos"): ("042532219adaf01d", "d4dfebbf1593357b"),
    ("block3d_platforms", "lift_left"): ("c3d45e2af1345bfc", "e12ed18f85fcc831", "09a4edb27e67fde3"),
    ("mug3d_platforms", "rotate_pos"): ("11c4bfadc3062bd3", "35b8fa9aa8c19bd2"),  # recorded when the world was added
}
PLAY_DIGESTS = {
    "block2d": ("57991c43f90e9b39", 150),
    "block3d_flat": (("2d232068642dd17b", "ffe8bd681e50b285"), 60),
    "mug3d_platforms": (("9096c7b490864908", "2e087c6e71d6e89a"), 60),
}  # seed 3, steps


def known(digests: str | tuple[str, ...]) -> tuple[str, ...]:
    """The digests of the machine kinds measured so far (one when they agree)."""
    return (digests,) if isinstance(digests, str) else digests


def _update(h, obs) -> None:
    for value in obs.values():
        h.update(np.ascontiguousarray(value).tobytes())


def goal_digest(world: str, task: str, seed: int) -> str:
    env = gym.make(WORLDS[world].gym_id, task=task, render_mode=None)
    obs, _ = env.reset(seed=seed)
    h = hashlib.sha256(np.ascontiguousarray(env.unwrapped.goal_demo).tobytes())
    _update(h, obs)
    for action in env.unwrapped.goal_demo:
        obs, _, terminated, truncated, info = env.step(action)
        _update(h, obs)
        h.update(bytes([bool(terminated), bool(truncated), bool(info["contact"])]))
        if terminated or truncated:
            break
    env.close()
    return h.hexdigest()[:16]


def play_digest(world: str, seed: int, steps: int) -> str:
    env = gym.make(WORLDS[world].gym_id, render_mode=None).unwrapped
    play = ScriptedPlay(world, np.random.default_rng(seed))
    obs, _ = env.reset(seed=seed)
    play.reset(obs)
    h = hashlib.sha256()
    for _ in range(steps):
        action = play.act(obs)
        if action is None:
            break
        h.update(np.asarray(action, np.float32).tobytes())
        obs, *_ = env.step(action)
        _update(h, obs)
    env.close()
    return h.hexdigest()[:16]


@pytest.mark.parametrize(("world", "task"), sorted(GOAL_DIGESTS))
def test_goal_demo_and_replay_are_unchanged(world, task):
    assert goal_digest(world, task, 0) in known(GOAL_DIGESTS[world, task])


@pytest.mark.parametrize("world", sorted(PLAY_DIGESTS))
def test_scripted_play_is_unchanged(world):
    digests, steps = PLAY_DIGESTS[world]
    assert play_digest(world, 3, steps) in known(digests)
