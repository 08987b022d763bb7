"""A checkpoint's rollout strip: ``lerobot-eval`` with videos on every task, cut into frames per task.

    python benchmarks/rollout_pictures.py pretrained/block2d/plato --world block2d \
        --out docs/results/block2d_cpu_rollouts.png

The benchmark draws the same strip from its own evaluation (``rollouts_plato.png``); this script
draws it for a checkpoint outside a benchmark folder, such as the shipped ones in ``pretrained/``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

from plato_lerobot.benchmark import pictures
from plato_lerobot.benchmark.presets import task_title
from plato_lerobot.scripts.plato_benchmark import world_tasks
from plato_lerobot.worlds.registry import WORLDS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("--world", required=True, choices=sorted(WORLDS))
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument(
        "--episodes", type=int, default=2, help="evaluation episodes per task (the strip shows the first)"
    )
    parser.add_argument("--frames", type=int, default=6)
    args = parser.parse_args()
    if not (args.checkpoint / "config.json").is_file():
        parser.error(f"{args.checkpoint} is not a checkpoint folder (no config.json): pass a pretrained_model folder")
    if args.episodes < 1 or args.frames < 2:
        parser.error("--episodes must be at least 1 and --frames at least 2")
    tasks = world_tasks(args.world)
    with tempfile.TemporaryDirectory() as folder:
        command = [
            str(Path(sys.executable).parent / "lerobot-eval"),
            f"--policy.path={args.checkpoint}",
            f"--env.type={WORLDS[args.world].env_type}",
            "--env.task=all",
            f"--eval.n_episodes={args.episodes}",
            f"--eval.batch_size={args.episodes}",
            "--eval.use_async_envs=false",
            "--policy.device=cpu",
            f"--output_dir={folder}/eval",
        ]
        print(f"lerobot-eval: {args.episodes} episode(s) per task, {len(tasks)} tasks (its own progress bar follows)")
        if subprocess.run(command).returncode != 0:
            raise SystemExit(f"lerobot-eval failed on {args.checkpoint} (its output is above); nothing was drawn")
        titles = [task_title(args.world, task) for task in tasks]
        path = pictures.rollout_strip(Path(folder) / "eval", tasks, titles, args.out, frames=args.frames)
    print(f"rollouts of {args.checkpoint} in {args.world}: {path}")


if __name__ == "__main__":
    main()
