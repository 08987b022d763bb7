"""Goal-demo success of a 3D world: each task's goal demo, replayed from the restored start, over many seeds.

For every task and seed: ``reset(seed)`` makes the goal with the task's scripted primitive and
restores the exact start; the goal demo's waypoints are then replayed and the episode's success
recorded (the evaluation's test: success at any step). On the first ``--idle-seeds`` seeds a second
env with the same seed does nothing (holds the end-effector where it is) for the whole episode;
that must never succeed. Each result is appended to ``--out`` (JSON lines) as it is measured, so
an interrupted run keeps what it did and a rerun skips it; seeds go round-robin over the tasks, so
a partial run covers every task.

    python benchmarks/goal_demo_sweep.py --world mug3d_platforms --seeds 50 --out /tmp/mug_goal_demos.jsonl
    python benchmarks/goal_demo_sweep.py --summarise /tmp/mug_goal_demos.jsonl [more.jsonl ...]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from do_nothing import do_nothing

import plato_lerobot  # noqa: F401  (registers the gym ids)
from plato_lerobot import features as F
from plato_lerobot.worlds.panda.geometry import euler_to_quat, quat_angle
from plato_lerobot.worlds.registry import world


def goal_outcome(start: np.ndarray, goal: np.ndarray) -> dict:
    """What the goal primitive did to the object (Panda worlds' layout): displacement, yaw turn, final tilt."""
    turn = (goal[8] - start[8] + np.pi) % (2 * np.pi) - np.pi
    tilt = quat_angle(euler_to_quat(goal[6:9]), euler_to_quat([0.0, 0.0, goal[8]]))
    return {
        "goal_move": [round(float(x), 4) for x in goal[0:3] - start[0:3]],
        "goal_turn_deg": round(float(np.degrees(turn)), 1),
        "goal_tilt_deg": round(float(np.degrees(tilt)), 1),
    }


def replay_succeeds(env, seed: int) -> tuple[bool, int, dict]:
    obs, _ = env.reset(seed=seed)
    outcome = goal_outcome(obs[F.ENV_ENVIRONMENT_STATE], env.unwrapped.goal)
    demo = env.unwrapped.goal_demo
    success = False
    for action in demo:
        _, _, terminated, truncated, info = env.step(action)
        success |= bool(info[F.INFO_IS_SUCCESS])
        if terminated or truncated:
            break
    return success, len(demo), outcome


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--world", default="mug3d_platforms")
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--first-seed", type=int, default=0, help="start here (split a sweep over processes)")
    parser.add_argument("--idle-seeds", type=int, default=5, help="seeds per task that also run the do-nothing policy")
    parser.add_argument("--tasks", default="all", help="comma list or all")
    parser.add_argument("--out", type=Path, required=True, help="JSON lines, appended; a rerun skips what is there")
    args = parser.parse_args(argv)
    spec = world(args.world)
    tasks = list(spec.tasks()) if args.tasks == "all" else args.tasks.split(",")
    done = set()
    if args.out.exists():
        done = {(r["task"], r["seed"]) for r in map(json.loads, args.out.read_text().splitlines()) if r}
    envs = {task: gym.make(spec.gym_id, task=task, render_mode=None) for task in tasks}
    idle_envs: dict[str, gym.Env] = {}
    with args.out.open("a") as out:
        for seed in range(args.first_seed, args.seeds):
            for task in tasks:
                if (task, seed) in done:
                    continue
                start = time.perf_counter()
                success, length, outcome = replay_succeeds(envs[task], seed)
                row = {"task": task, "seed": seed, "replay_success": success, "demo_length": length, **outcome}
                if seed < args.idle_seeds:
                    idle = idle_envs.setdefault(task, gym.make(spec.gym_id, task=task, render_mode=None))
                    row["idle_success"] = do_nothing(idle, seed)["idle_success"]
                row["seconds"] = round(time.perf_counter() - start, 2)
                out.write(json.dumps(row) + "\n")
                out.flush()
    summarise(args.out)


def summarise(*paths: Path) -> None:
    """The per-task table of one or more result files (``python goal_demo_sweep.py --summarise a.jsonl b.jsonl``)."""
    rows = [json.loads(line) for path in paths for line in path.read_text().splitlines() if line]
    tasks = list(dict.fromkeys(r["task"] for r in rows))
    print(
        "| task | seeds | goal-demo replay success | do-nothing success | mean demo length | goal upright (tilt < 10 deg) "
        "| mean goal move (m) | mean goal turn (deg) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for task in tasks:
        mine = [r for r in rows if r["task"] == task]
        idle = [r["idle_success"] for r in mine if "idle_success" in r]
        judged = [r for r in mine if "goal_move" in r]
        upright = f"{100 * np.mean([r['goal_tilt_deg'] < 10 for r in judged]):.0f} % ({len(judged)})" if judged else "-"
        move = np.round(np.mean([r["goal_move"] for r in judged], axis=0), 3).tolist() if judged else "-"
        turn = f"{np.mean([r['goal_turn_deg'] for r in judged]):+.0f}" if judged else "-"
        print(
            f"| {task} | {len(mine)} | {100 * np.mean([r['replay_success'] for r in mine]):.0f} % | "
            f"{100 * np.mean(idle) if idle else float('nan'):.0f} % ({len(idle)} seeds) | "
            f"{np.mean([r['demo_length'] for r in mine]):.0f} | {upright} | {move} | {turn} |"
        )


if __name__ == "__main__":
    import sys

    if sys.argv[1:2] == ["--summarise"]:
        summarise(*map(Path, sys.argv[2:]))
    else:
        main()
