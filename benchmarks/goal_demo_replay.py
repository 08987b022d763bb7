"""Goal-demo replay success per task: reset(seed), replay ``goal_demo`` from the restored start, count successes; and doing nothing.

    python benchmarks/goal_demo_replay.py --world playroom3d [--seeds 50] [--idle-seeds 10] [--tasks a,b] [--json out.json]

For every task and seed 0..N-1 the world draws a start, makes the goal with the task's scripted
primitive and restores the exact start (pybullet saveState/restoreState); replaying the stored
waypoints must reach the goal (issue 12: >= 95 % per task over 50 seeds). On the first
``--idle-seeds`` seeds the same start and goal are also played with the do-nothing policy (a
waypoint at the end-effector's own pose), which must never succeed.
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np

import plato_lerobot  # noqa: F401  (registers the gym ids)
from plato_lerobot import features as F
from plato_lerobot.envs.registry import world


def hold_still(obs: dict) -> np.ndarray:
    agent = obs[F.ENV_AGENT_POS]
    return np.array([*agent[0:6], agent[12]], np.float32)


def run_episode(env, seed: int, policy=None) -> bool:
    obs, _ = env.reset(seed=seed)
    actions = iter(env.unwrapped.goal_demo) if policy is None else None
    while True:
        action = next(actions, None) if policy is None else policy(obs)
        if action is None:
            return False
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return bool(info[F.INFO_IS_SUCCESS])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--world", default="playroom3d")
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--idle-seeds", type=int, default=10)
    parser.add_argument("--tasks", default="all")
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    spec = world(args.world)
    tasks = list(spec.tasks()) if args.tasks == "all" else args.tasks.split(",")
    results = {}
    for task in tasks:
        env = gym.make(spec.gym_id, task=task, render_mode=None, disable_env_checker=True)
        start = time.perf_counter()
        replay = [run_episode(env, seed) for seed in range(args.seeds)]
        idle = [run_episode(env, seed, hold_still) for seed in range(args.idle_seeds)]
        env.close()
        results[task] = {"replay_success": float(np.mean(replay)), "replay_n": len(replay),
                         "failed_seeds": [s for s, ok in enumerate(replay) if not ok],
                         "idle_success": float(np.mean(idle)) if idle else None, "idle_n": len(idle),
                         "seconds": round(time.perf_counter() - start, 1)}
        r = results[task]
        print(f"{task:<14} replay {100 * r['replay_success']:5.1f} % of {r['replay_n']}  "
              f"do-nothing {100 * (r['idle_success'] or 0):5.1f} % of {r['idle_n']}  ({r['seconds']} s)", flush=True)
        if args.json:
            with open(args.json, "w") as f:
                json.dump({"world": args.world, "tasks": results}, f, indent=1)


if __name__ == "__main__":
    main()
