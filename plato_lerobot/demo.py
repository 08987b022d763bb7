"""``plato-demo``: the README's main job on its embedded default.

Plays scripted Block2D play (the demonstrator chaining randomised primitives without resets),
then checks every evaluation task with its oracle: the goal's own scripted waypoints replayed
from the restored start. A world whose oracle does not reach its goals cannot grade a policy,
so this is the first thing to look at after installing.
"""

from __future__ import annotations

import argparse
import collections
import time

import numpy as np
from tqdm import tqdm

from plato_lerobot import features as F
from plato_lerobot.envs.block2d import TASKS, Block2DEnv
from plato_lerobot.play.demonstrator import ScriptedPlay


def play_summary(episodes: int, seed: int) -> dict:
    """Run scripted play; count frames, contact frames and primitives by name."""
    env, play = Block2DEnv(), ScriptedPlay("block2d", np.random.default_rng(seed))
    primitives, frames, contact = collections.Counter(), 0, 0
    for episode in tqdm(range(episodes), desc="scripted play", unit="episode"):
        obs, _ = env.reset(seed=seed + episode)
        play.reset(obs)
        current = None
        while (action := play.act(obs)) is not None:
            if play.primitive is not current:
                current = play.primitive
                primitives[play.task] += 1
            obs, _, _, truncated, info = env.step(action)
            frames += 1
            contact += info[F.INFO_CONTACT]
            if truncated:
                break
    return {"frames": frames, "contact_frames": contact, "primitives": primitives}


def oracle_success(task: str, episodes: int, seed: int) -> float:
    """Fraction of episodes in which replaying ``goal_demo`` reaches the goal."""
    env, successes = Block2DEnv(task=task), 0
    for episode in range(episodes):
        env.reset(seed=seed + episode)
        for action in env.goal_demo:
            _, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        successes += bool(info[F.INFO_IS_SUCCESS])
    return successes / episodes


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--play-episodes", type=int, default=50)
    parser.add_argument("--task-episodes", type=int, default=20, help="episodes per task for the oracle check")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    start = time.perf_counter()
    play = play_summary(args.play_episodes, args.seed)
    hours = play["frames"] / F.FPS / 3600
    print(f"\nScripted play: {args.play_episodes} episodes, {play['frames']} frames ({hours:.2f} h at 10 Hz), "
          f"{play['contact_frames'] / max(play['frames'], 1):.0%} of frames in contact.")
    for name, count in play["primitives"].most_common():
        print(f"  {name:<18} {count:>4}")

    print(f"\nOracle success per task (goal demo replayed from the restored start, {args.task_episodes} episodes each):")
    print(f"  {'task':<12} success")
    for task in tqdm(sorted(TASKS), desc="tasks", unit="task", leave=False):
        print(f"  {task:<12} {oracle_success(task, args.task_episodes, args.seed):.0%}")
    print(f"\nDone in {time.perf_counter() - start:.0f} s.")


if __name__ == "__main__":
    main()
