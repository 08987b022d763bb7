"""Block2D speed, single core: env steps/s in scripted free play and task resets/s per task.

    python benchmarks/bench_block2d.py [--seconds 10]

Target (issue 2): at least 2,000 steps/s (200x real time) per core.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from plato_lerobot.envs.block2d import TASKS, Block2DEnv
from plato_lerobot.play.demonstrator import ScriptedPlay


def free_play_steps_per_second(seconds: float) -> tuple[float, float]:
    """(steps/s including the demonstrator, steps/s of env.step alone)."""
    env, play = Block2DEnv(), ScriptedPlay("block2d", np.random.default_rng(0))
    steps, step_time, start, episode = 0, 0.0, time.perf_counter(), 0
    while time.perf_counter() - start < seconds:
        obs, _ = env.reset(seed=episode)
        play.reset(obs)
        episode += 1
        while (action := play.act(obs)) is not None:
            t = time.perf_counter()
            obs, _, _, truncated, _ = env.step(action)
            step_time += time.perf_counter() - t
            steps += 1
            if truncated:
                break
    return steps / (time.perf_counter() - start), steps / step_time


def task_resets_per_second(task: str, resets: int) -> float:
    env = Block2DEnv(task=task)
    start = time.perf_counter()
    for seed in range(resets):
        env.reset(seed=seed)
    return resets / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--resets", type=int, default=50)
    args = parser.parse_args()
    with_play, env_only = free_play_steps_per_second(args.seconds)
    print(f"free play: {with_play:,.0f} steps/s with the scripted demonstrator, {env_only:,.0f} steps/s env.step alone")
    for task in sorted(TASKS):
        print(f"task reset {task:<12} {task_resets_per_second(task, args.resets):6.1f} resets/s")


if __name__ == "__main__":
    main()
