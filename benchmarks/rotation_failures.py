"""How a checkpoint fails the 3D rotation tasks: no grasp, the wrong way, or too little.

    python benchmarks/rotation_failures.py pretrained/block3d_flat/plato --world block3d_flat --episodes 10 --out F.json

For each rotation task (``rotate_pos``, ``rotate_neg``) and evaluation seed (100000 onwards, as
``lerobot-eval`` in the benchmark's seed 0), one rollout with the prior's z, as ``lerobot-eval`` runs it.
Per episode: success, the object's yaw change against the goal's (wrapped to +-180 degrees), whether
both finger pads ever touched the object, and the gripper's yaw change while the gripper was
commanded closed. A rotation that turns the object the wrong way is a different fault from one
that never grasps it or stops short; ``plato-diagnose``'s success rates do not tell them apart.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from tqdm import tqdm

import plato_lerobot  # noqa: F401  registers the worlds and policies
from plato_lerobot import features as F
from plato_lerobot.benchmark.diagnostics import load_policy, to_policy
from plato_lerobot.worlds.registry import WORLDS

CLOSED = 128  # gripper command above which the hand is closing (0 open .. 255 closed)


def layout(world: str) -> tuple[int, int, list[int], int]:
    """Where the object's yaw, the gripper's yaw, the finger contacts and the gripper command are (registry names)."""
    spec = WORLDS[world]
    robot = spec.agent_pos_names
    fingers = [robot.index("finger_left_contact"), robot.index("finger_right_contact")]
    return (
        spec.environment_state_names.index("yaw"),
        robot.index("ee_yaw"),
        fingers,
        spec.action_names.index("target_gripper"),
    )


def wrapped_degrees(angle: float) -> float:
    return float(np.degrees((angle + np.pi) % (2 * np.pi) - np.pi))


def rollout(world: str, task: str, seed: int, policy, preprocess, postprocess) -> dict:
    yaw, ee_yaw, fingers, gripper = layout(world)
    env = gym.make(WORLDS[world].gym_id, task=task, render_mode=None, disable_env_checker=True)
    obs, _ = env.reset(seed=seed)
    policy.reset()
    start_yaw, goal_yaw = obs[F.ENV_ENVIRONMENT_STATE][yaw], obs[F.ENV_GOAL][yaw]
    success, both_fingers, turned_closed, steps = False, False, 0.0, 0
    while True:
        with torch.no_grad():
            action = postprocess(policy.select_action(preprocess(to_policy(obs))))[0].numpy()
        before = obs[F.ENV_AGENT_POS][ee_yaw]
        obs, _, terminated, truncated, info = env.step(action)
        if action[gripper] > CLOSED:
            turned_closed += wrapped_degrees(obs[F.ENV_AGENT_POS][ee_yaw] - before)
        both_fingers |= bool(np.all(obs[F.ENV_AGENT_POS][fingers] > 0.5))
        success |= bool(info[F.INFO_IS_SUCCESS])
        steps += 1
        if terminated or truncated:
            env.close()
            break
    goal_turn = wrapped_degrees(goal_yaw - start_yaw)
    turn = wrapped_degrees(obs[F.ENV_ENVIRONMENT_STATE][yaw] - start_yaw)
    return {
        "task": task,
        "seed": seed,
        "success": success,
        "goal_turn_deg": round(goal_turn, 1),
        "object_turn_deg": round(turn, 1),
        "wrong_way": bool(np.sign(turn) != np.sign(goal_turn) and abs(turn) > 15),
        "both_fingers_touched": both_fingers,
        "gripper_turn_while_closed_deg": round(turned_closed, 1),
        "steps": steps,
    }


def summarise(rows: list[dict]) -> dict:
    tasks = sorted({row["task"] for row in rows})
    summary = {}
    for task in tasks:
        mine = [row for row in rows if row["task"] == task]
        failed = [row for row in mine if not row["success"]]
        summary[task] = {
            "episodes": len(mine),
            "success_%": round(100 * float(np.mean([row["success"] for row in mine])), 1),
            "failures_wrong_way": sum(row["wrong_way"] for row in failed),
            "failures_without_both_pads": sum(not row["both_fingers_touched"] for row in failed),
            "failures_too_little": sum(
                not row["wrong_way"] and abs(row["object_turn_deg"]) < abs(row["goal_turn_deg"]) for row in failed
            ),
        }
    return summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoint", help="a pretrained_model folder")
    parser.add_argument("--world", default="block3d_flat", choices=["block3d_flat", "mug3d_platforms"])
    parser.add_argument("--episodes", type=int, default=10, help="episodes per rotation task")
    parser.add_argument("--out", type=Path, help="JSON with every episode and the summary")
    args = parser.parse_args()
    torch.set_num_threads(1)
    policy, preprocess, postprocess = load_policy(args.checkpoint)
    tasks = [task for task in WORLDS[args.world].tasks() if task.startswith("rotate")]
    jobs = [(task, 100_000 + episode) for task in tasks for episode in range(args.episodes)]
    rows = [rollout(args.world, task, seed, policy, preprocess, postprocess) for task, seed in tqdm(jobs, "rollouts")]
    summary = summarise(rows)
    for task, line in summary.items():
        print(f"{task}: {line}")
    if args.out:
        args.out.write_text(json.dumps({"checkpoint": args.checkpoint, "summary": summary, "episodes": rows}, indent=1))
        print(f"-> {args.out}")


if __name__ == "__main__":
    main()
