"""Panda-world speed, single core: env steps/s in scripted play and task resets/s per task, and where the time goes.

    python benchmarks/bench_block3d.py [--seconds 20] [--resets 3] [--worlds block3d_flat,mug3d_platforms,playroom3d] [--tasks all]

Any registered Panda world (``--worlds``; default the two block worlds). Target: at least
100 env steps/s (10x real time) per core with the released physics.
"""

from __future__ import annotations

import argparse
import time

from play_timing import time_scripted_play

from plato_lerobot.worlds.panda import tabletop as base
from plato_lerobot.worlds.registry import load, world as world_spec


class Timed:
    """Wraps the env's physics and controller calls to split a step's time."""

    def __init__(self, env):
        self.sim = self.control = 0.0
        step, control = env.bullet.stepSimulation, env._control

        def timed_step():
            t = time.perf_counter()
            step()
            self.sim += time.perf_counter() - t

        def timed_control(*args):
            t = time.perf_counter()
            control(*args)
            self.control += time.perf_counter() - t

        env._control = timed_control
        env.bullet.stepSimulation = timed_step


def play_steps_per_second(cls, world: str, seconds: float, substeps: int) -> dict:
    env = cls(render_mode=None, num_substeps=substeps)
    env.reset(seed=0)
    timer = Timed(env)
    cpu = time.process_time()
    t = time_scripted_play(env, world, seconds)
    cpu = time.process_time() - cpu
    return {
        "with_play": t.with_play,
        "env_only": t.env_only,
        "per_cpu_second": t.steps / cpu,
        "cpu_share": cpu / t.total,
        "sim_ms": 1e3 * timer.sim / t.steps,
        "control_ms": 1e3 * timer.control / t.steps,
        "step_ms": 1e3 * t.step_time / t.steps,
        "reset_ms": 1e3 * t.reset_time / t.episodes,
        "episodes": t.episodes,
        "steps": t.steps,
    }


def task_resets_per_second(cls, task: str, resets: int, substeps: int) -> tuple[float, float]:
    """(resets/s, env steps simulated per second during those resets)."""
    env = cls(task=task, render_mode=None, num_substeps=substeps)
    start, steps = time.perf_counter(), 0
    for seed in range(resets):
        env.reset(seed=seed)
        steps += len(env.goal_demo) + base.START_SETTLE_STEPS
    seconds = time.perf_counter() - start
    env.close()
    return resets / seconds, steps / seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--resets", type=int, default=3)
    parser.add_argument(
        "--substeps", type=int, default=base.NUM_SUBSTEPS, help="pybullet substeps (the released code: 40)"
    )
    parser.add_argument("--worlds", default="block3d_flat,block3d_platforms", help="comma-separated registry names")
    parser.add_argument("--tasks", default="all", help="task resets to time: comma-separated, 'all' or 'none'")
    args = parser.parse_args()
    for world in args.worlds.split(","):
        cls = load(world_spec(world).entry_point)
        if not issubclass(cls, base.PandaTabletopEnv):
            raise SystemExit(f"{world} is not a Panda world")
        r = play_steps_per_second(cls, world, args.seconds, args.substeps)
        print(
            f"{world} play: {r['with_play']:.0f} steps/s with the demonstrator and resets, {r['env_only']:.0f} steps/s "
            f"env.step alone ({r['steps']} steps, {r['episodes']} episodes); {r['per_cpu_second']:.0f} steps per CPU "
            f"second with play and resets (this process got {100 * r['cpu_share']:.0f} % of a core)"
        )
        print(
            f"  per env step {r['step_ms']:.1f} ms = stepSimulation x5 {r['sim_ms']:.1f} ms + OSC x5 {r['control_ms']:.1f} ms "
            f"+ obs/P-law {r['step_ms'] - r['sim_ms'] - r['control_ms']:.1f} ms; free-play reset {r['reset_ms']:.0f} ms"
        )
        tasks = [] if args.tasks == "none" else list(cls.TASKS) if args.tasks == "all" else args.tasks.split(",")
        for task in tasks:
            resets, steps = task_resets_per_second(cls, task, args.resets, args.substeps)
            print(f"  task reset {task:<14} {resets:5.2f} resets/s ({steps:.0f} simulated steps/s)")


if __name__ == "__main__":
    main()
