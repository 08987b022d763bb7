"""``plato-demo``: the README's main job on its embedded default (local folders, no Hub).

1. A quick check of the world: every evaluation task's oracle (the goal's own scripted waypoints
   replayed from the restored start) must reach its goal, or the world cannot grade a policy.
2. The ``demo`` preset of ``plato-benchmark`` on Block2D (the cpu recipe for 2,000 steps, 1 seed): record
   scripted play, segment it, train PLATO, Play-LMP and Play-GCBC with ``lerobot-train``, evaluate
   every task with ``lerobot-eval``, and print the table next to the paper's with the paths of
   results.md / .csv / .json, the bar chart and the latent t-SNE.

Extra arguments go to ``plato-benchmark`` (e.g. ``plato-demo --steps 3000 --seeds 0 1``).
"""

from __future__ import annotations

import argparse
import collections
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from plato_lerobot import features as F
from plato_lerobot.play.demonstrator import ScriptedPlay
from plato_lerobot.worlds.block2d.env import TASKS, Block2DEnv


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


def oracle_check(episodes: int, seed: int) -> None:
    print(f"Oracle success per task (goal demo replayed from the restored start, {episodes} episodes each):")
    for task in sorted(TASKS):
        print(f"  {task:<12} {oracle_success(task, episodes, seed):.0%}", flush=True)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--output", type=Path, default=Path("outputs/demo"), help="demo folder (reruns resume)")
    parser.add_argument("--preset", default="demo", help="benchmark preset (default demo)")
    parser.add_argument("--oracle-episodes", type=int, default=5, help="episodes per task of the oracle check")
    parser.add_argument("--no-oracle", action="store_true", help="skip the oracle check")
    parser.add_argument("--play-summary", type=int, metavar="EPISODES", help="also summarise this much scripted play")
    parser.add_argument("--seed", type=int, default=0)
    args, rest = parser.parse_known_args(argv)

    start = time.perf_counter()
    if args.play_summary:
        play = play_summary(args.play_summary, args.seed)
        hours = play["frames"] / F.FPS / 3600
        print(
            f"Scripted play: {args.play_summary} episodes, {play['frames']} frames ({hours:.2f} h at 10 Hz), "
            f"{play['contact_frames'] / max(play['frames'], 1):.0%} of frames in contact."
        )
        for name, count in play["primitives"].most_common():
            print(f"  {name:<18} {count:>4}")
    if not args.no_oracle:
        oracle_check(args.oracle_episodes, args.seed)
        print()

    from plato_lerobot.scripts import plato_benchmark as cli

    # Both cores by default (a later --jobs in the arguments wins): the preset is sized for it.
    bench_argv = ["--world", "block2d", "--preset", args.preset, "--output", str(args.output), "--jobs", "2", *rest]
    bench_args = cli.build_parser().parse_args(bench_argv)
    if bench_args.background:
        cli.detach(bench_argv, args.output)
        return
    try:
        outcome = cli.run_benchmark(
            "block2d",
            cli.resolve_preset(bench_args),
            args.output,
            jobs=bench_args.jobs,
            tsne=not bench_args.no_tsne,
            quiet=bench_args.quiet,
        )
    except cli.StageFailedError as error:
        print(f"\nplato-demo stopped: {error}\nRerun `plato-demo` to continue: finished stages are kept.")
        raise SystemExit(1) from None
    cli.print_summary(outcome)
    print(
        f"plato-demo done in {(time.perf_counter() - start) / 60:.1f} min. Next: open {args.output / 'results.md'}, "
        f"or load {args.output / 'runs/plato/seed0/train/checkpoints/last/pretrained_model'} in "
        "examples/pretrained_plato.ipynb (PLATO_CHECKPOINT=...)."
    )


if __name__ == "__main__":
    main()
