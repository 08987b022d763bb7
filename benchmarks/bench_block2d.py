"""Block2D speed, single core: env steps/s in scripted free play and task resets/s per task.

    python benchmarks/bench_block2d.py [--seconds 10]

Target: at least 2,000 steps/s (200x real time) per core.
"""

from __future__ import annotations

import argparse
import time

from play_timing import time_scripted_play

from plato_lerobot.worlds.block2d.env import TASKS, Block2DEnv


def free_play_steps_per_second(seconds: float) -> tuple[float, float]:
    """(steps/s including the demonstrator, steps/s of env.step alone)."""
    timing = time_scripted_play(Block2DEnv(), "block2d", seconds)
    return timing.with_play, timing.env_only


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
