"""Learning curve: success against training samples, per method, on one segmented Block2D dataset.

Trains each method once with ``lerobot-train`` (a checkpoint every ``--every`` steps) with the
benchmark's settings for it (configs/block2d/<method>.json), scores every checkpoint with
``lerobot-eval`` on all tasks, and writes ``<out>/learning_curve.{json,png}``. ``--jobs 2`` trains
two methods at a time (one core each).
The training L1 logged at each checkpoint is kept next to success, because on play data a lower
L1 can mean *more* copying (see docs/notes.md, "The copycat problem")::

    python benchmarks/learning_curve.py --dataset data/block2d_play_segmented --repo-id local/block2d_play_segmented \\
        --methods plato play_lmp play_gcbc --steps 3000 --every 750 --batch-size 16 --windows-per-frame 8 \\
        --lr 3e-3 --jobs 2 --out outputs/curve
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from plato_lerobot.benchmark.presets import METHODS
from plato_lerobot.benchmark.runner import policy_overrides

BIN = Path(sys.executable).parent
L1_LINE = re.compile(r"step:\S+ .*? l1:(?P<l1>[\d.]+)")


def run(args: list[str], log: Path) -> None:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1"}
    with log.open("w") as handle:
        done = subprocess.run(args, stdout=handle, stderr=subprocess.STDOUT, env=env)
    if done.returncode:
        raise SystemExit(f"{args[0]} failed, see {log}")


def policy_flags(method: str, args) -> list[str]:
    """The benchmark's flags for ``method`` (its Block2D config), then this run's lr, k and extras."""
    flags = [f for f in policy_overrides("block2d", method, "cpu") if not f.startswith("--policy.optimizer_lr=")]
    return [
        *flags,
        f"--policy.optimizer_lr={args.lr}",
        f"--policy.windows_per_frame={args.windows_per_frame}",
        *args.policy_flag,
    ]


def train(method: str, args, out: Path) -> dict[int, float]:
    run(
        [
            str(BIN / "lerobot-train"),
            f"--policy.type={method}",
            f"--dataset.repo_id={args.repo_id}",
            f"--dataset.root={args.dataset}",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            f"--batch_size={args.batch_size}",
            f"--steps={args.steps}",
            f"--save_freq={args.every}",
            f"--log_freq={args.every}",
            "--num_workers=0",
            f"--seed={args.seed}",
            f"--output_dir={out}",
            "--wandb.enable=false",
            *policy_flags(method, args),
        ],
        out.with_suffix(".train.log"),
    )
    log = out.with_suffix(".train.log").read_text(errors="replace")
    # LeRobot rounds the logged step ("2K" for 1500), so the k-th log line is step k * every
    values = [float(m["l1"]) for m in L1_LINE.finditer(log)]
    return dict(zip(range(args.every, args.steps + 1, args.every), values, strict=False))


def evaluate(checkpoint: Path, args, out: Path) -> float:
    run(
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={checkpoint}",
            "--env.type=plato_block2d",
            "--env.task=all",
            f"--eval.n_episodes={args.episodes}",
            "--eval.batch_size=10",
            "--eval.use_async_envs=false",
            "--policy.device=cpu",
            f"--seed={100_000 + args.seed}",
            f"--output_dir={out}",
        ],
        out.with_suffix(".log"),
    )
    return json.loads((out / "eval_info.json").read_text())["overall"]["pc_success"]


def curve(method: str, args) -> list[dict]:
    """Train ``method`` once and score each of its checkpoints."""
    from lerobot.common.train_utils import get_step_identifier

    run_dir = args.out / method
    l1 = train(method, args, run_dir)
    points = []
    for step in range(args.every, args.steps + 1, args.every):
        checkpoint = run_dir / "checkpoints" / get_step_identifier(step, args.steps) / "pretrained_model"
        success = evaluate(checkpoint, args, args.out / f"{method}_eval_{step}")
        samples = step * args.batch_size * args.windows_per_frame
        points.append({"step": step, "samples": samples, "success": success, "l1": l1.get(step)})
        print(f"{method} step {step}: success {success:.1f} %, l1 {l1.get(step)}", flush=True)
    return points


def plot(curves: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3.5))
    for method, points in curves.items():
        samples = [p["samples"] for p in points]
        left.plot(samples, [p["success"] for p in points], marker="o", label=method)
        right.plot(samples, [p["l1"] for p in points], marker="o", label=method)
    left.set(xlabel="training samples (windows)", ylabel="success % (all tasks)", title="success")
    right.set(xlabel="training samples (windows)", ylabel="training L1 (normalised)", title="fit")
    left.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--dataset", type=Path, required=True)
    parser.add_argument("--repo-id", required=True)
    parser.add_argument("--methods", nargs="+", default=["plato", "play_lmp", "play_gcbc"])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--every", type=int, default=500)
    parser.add_argument("--batch-size", type=int, default=128)
    parser.add_argument(
        "--windows-per-frame",
        type=int,
        default=1,
        help="--policy.windows_per_frame: windows per loaded frame (samples = steps x batch x k)",
    )
    parser.add_argument("--lr", type=float, default=3e-3)
    parser.add_argument("--episodes", type=int, default=20, help="evaluation episodes per task")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--policy-flag", action="append", default=[], help="extra --policy.* flag, repeatable")
    parser.add_argument("--jobs", type=int, default=1, help="methods trained at the same time")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    if args.every < 1 or args.steps < args.every or args.steps % args.every:
        parser.error(f"--steps ({args.steps}) must be a positive multiple of --every ({args.every})")
    if not (args.dataset / "meta" / "info.json").exists():
        parser.error(f"{args.dataset} is not a LeRobotDataset: pass plato-segment's --output")
    unknown = [method for method in args.methods if method not in METHODS]
    if unknown:
        parser.error(f"unknown methods {unknown}; choose from {list(METHODS)}")
    args.out.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(max_workers=max(args.jobs, 1)) as pool:
        curves = dict(zip(args.methods, pool.map(lambda method: curve(method, args), args.methods), strict=True))
    (args.out / "learning_curve.json").write_text(
        json.dumps({"args": {k: str(v) for k, v in vars(args).items()}, "curves": curves}, indent=2)
    )
    plot(curves, args.out / "learning_curve.png")
    print(f"-> {args.out / 'learning_curve.json'}, {args.out / 'learning_curve.png'}")


if __name__ == "__main__":
    main()
