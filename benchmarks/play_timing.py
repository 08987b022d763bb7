"""The timed scripted-play loop the world benchmarks share."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from plato_lerobot.play.demonstrator import ScriptedPlay


@dataclass
class PlayTiming:
    steps: int
    episodes: int
    total: float  # wall seconds, demonstrator and resets included
    step_time: float  # seconds inside env.step
    reset_time: float  # seconds inside env.reset

    @property
    def with_play(self) -> float:
        return self.steps / self.total

    @property
    def env_only(self) -> float:
        return self.steps / self.step_time


def time_scripted_play(env, world: str, seconds: float) -> PlayTiming:
    """Play scripted episodes (seeds 0, 1, ...) for about ``seconds``, timing env.step and env.reset."""
    play = ScriptedPlay(world, np.random.default_rng(0))
    steps, step_time, reset_time, start, episode = 0, 0.0, 0.0, time.perf_counter(), 0
    while time.perf_counter() - start < seconds:
        t = time.perf_counter()
        obs, _ = env.reset(seed=episode)
        reset_time += time.perf_counter() - t
        play.reset(obs)
        episode += 1
        while (action := play.act(obs)) is not None:
            t = time.perf_counter()
            obs, _, _, truncated, _ = env.step(action)
            step_time += time.perf_counter() - t
            steps += 1
            if truncated:
                break
    return PlayTiming(steps, episode, time.perf_counter() - start, step_time, reset_time)
