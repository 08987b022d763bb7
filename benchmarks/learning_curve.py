"""Learning curve: success against training samples, per method, on one segmented play dataset.

Trains each method once with ``lerobot-train`` (a checkpoint every ``--every`` steps) with the
benchmark's cpu recipe for it (``configs/<world>/<method>.json`` with the preset's learning rate and
windows per frame for the play methods; ACT and Diffusion Policy keep their configs' own), scores
every checkpoint with ``lerobot-eval`` on all tasks (the benchmark's evaluation seeds), and writes
``<out>/learning_curve.{json,png}``. ``--jobs 2`` trains two methods at a time (one core each).

A sample is what one step's loss is averaged over: a window of frames for the play methods, one
frame with its action chunk for gc_act / gc_diffusion; samples = steps x batch x the checkpoint's
``windows_per_frame``, so the x axis compares the data each method has seen.
The training L1 logged at each checkpoint is kept next to success, because on play data a lower
L1 can mean *more* copying (see docs/notes.md, "The copycat problem"). A rerun with the same
``--out`` keeps finished trainings and evaluations, so a long curve can be resumed; a rerun with a
larger ``--steps`` (same ``--every``) continues a finished training with ``lerobot-train --resume``,
which LeRobot makes sample-exact, so 18,000 steps then 36,000 are one 36,000-step run. That holds
for a constant learning rate only: a method with a schedule (Diffusion Policy's cosine, sized to the
total steps) is refused and trains afresh in another ``--out``::

    python benchmarks/learning_curve.py --dataset data/block2d_play_segmented --repo-id local/block2d_play_segmented \\
        --methods plato play_lmp play_gcbc --steps 3000 --every 750 --batch-size 16 --jobs 2 --out outputs/curve

    # LeRobot's ACT, beside PLATO's committed curve:
    python benchmarks/learning_curve.py --dataset ... --repo-id ... --methods gc_act --steps 24000 --every 4000 \\
        --batch-size 16 --policy-flag=--policy.dim_model=128 --reference docs/results/block2d_cpu_learning_curve.json \\
        --out outputs/curve_act
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from plato_lerobot.benchmark.presets import GC_METHODS, METHOD_NAMES, METHODS, preset_for
from plato_lerobot.benchmark.runner import (
    L1_LINE,
    command_path,
    lerobot_eval_args,
    parse_eval_info,
    recipe_flags,
    trained_windows_per_frame,
)
from plato_lerobot.scripts.arguments import positive
from plato_lerobot.worlds.registry import WORLDS

CONTINUATION_LOG = re.compile(r"\.train_(?P<first>\d+)_to_\d+\.log")


def run(args: list[str], log: Path) -> None:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1"}
    with log.open("w") as handle:
        done = subprocess.run(args, stdout=handle, stderr=subprocess.STDOUT, env=env)
    if done.returncode:
        raise SystemExit(f"{Path(args[0]).name} failed, see {log}")


def recipe(args):
    """The cpu preset as this world runs it, with this run's learning rate and windows per frame."""
    return preset_for("cpu", args.world).with_overrides(optimizer_lr=args.lr, windows_per_frame=args.windows_per_frame)


def policy_flags(method: str, args) -> list[str]:
    """The benchmark's flags for ``method`` in this world, then this run's lr and extras.

    The preset's lr is tuned for the play methods only (``recipe_flags`` leaves gc_* theirs); an explicit
    ``--lr`` is every method's."""
    flags = recipe_flags(args.world, method, recipe(args))
    if args.lr is not None and method in GC_METHODS:
        flags = [f for f in flags if not f.startswith("--policy.optimizer_lr=")] + [f"--policy.optimizer_lr={args.lr}"]
    return [*flags, *args.policy_flag]


def checkpoint(run_dir: Path, step: int, steps: int) -> Path:
    """The checkpoint of ``step``; an extended run keeps the names its first ``--steps`` gave (zero-padded)."""
    from lerobot.common.train_utils import get_step_identifier

    for saved in (run_dir / "checkpoints").glob("[0-9]*"):
        if int(saved.name) == step:
            return saved / "pretrained_model"
    return run_dir / "checkpoints" / get_step_identifier(step, steps) / "pretrained_model"


def trained_steps(run_dir: Path) -> int:
    """The step of the run's last checkpoint (0 when it has none)."""
    state = run_dir / "checkpoints" / "last" / "training_state" / "training_step.json"
    return json.loads(state.read_text())["step"] if state.exists() else 0


def train_flags(method: str, args, out: Path) -> list[str]:
    """What this run's ``lerobot-train`` is given, fresh or resumed (resumed, the same flags override the
    checkpoint's config, so a changed setting would show in its train_config.json)."""
    return [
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
    ]


def extension_refusal(method: str, out: Path, done: int, args) -> str | None:
    """Why the finished ``done``-step training in ``out`` cannot be continued to ``--steps``, or None."""
    from lerobot.configs import PreTrainedConfig

    if PreTrainedConfig.get_choice_class(method)().get_scheduler_preset() is not None:
        return (
            f"{method}: {out} holds a finished {done}-step training and {method}'s learning-rate schedule is sized to "
            f"the total steps, so continuing it to {args.steps} is not a {args.steps}-step run: use another --out"
        )
    if done % args.every:
        return f"{method}: {out} was saved every other number of steps than --every {args.every}: use another --out"
    return None


def train(method: str, args, out: Path) -> dict[int, float]:
    """Train once (kept if its last checkpoint and log are there; continued if a shorter run finished) and read
    the L1 logged at each checkpoint."""
    log_path = out.with_suffix(".train.log")
    done = trained_steps(out) if log_path.exists() else 0
    if done >= args.steps:
        if not checkpoint(out, args.steps, args.steps).exists():
            raise SystemExit(f"{method}: {out} holds a {done}-step training with no checkpoint at step {args.steps}")
        print(f"{method}: trained before, kept ({out})", flush=True)
    elif done:
        if refusal := extension_refusal(method, out, done, args):
            raise SystemExit(refusal)
        more = out.with_suffix(f".train_{done}_to_{args.steps}.log")
        print(f"{method}: continuing {done} -> {args.steps} steps (progress: tail -f {more})", flush=True)
        config = out / "checkpoints" / "last" / "pretrained_model" / "train_config.json"
        run(
            [
                command_path("lerobot-train"),
                "--resume=true",
                f"--config_path={config}",
                *train_flags(method, args, out),
            ],
            more,
        )
    else:
        print(
            f"{method}: training {args.steps} steps x batch {args.batch_size} (progress: tail -f {log_path})",
            flush=True,
        )
        run([command_path("lerobot-train"), *train_flags(method, args, out)], log_path)
    # LeRobot rounds the logged step ("2K" for 1500), so the k-th log line of a run from step s is s + k * every
    l1 = {}
    for log, first in training_logs(out):
        values = [float(m["l1"]) for m in L1_LINE.finditer(log.read_text(errors="replace"))]
        l1.update(zip(range(first + args.every, args.steps + 1, args.every), values, strict=False))
    return l1


def training_logs(out: Path) -> list[tuple[Path, int]]:
    """The run's training logs with the step each began at: the first run's, then each continuation's."""
    continued = []
    for log in out.parent.glob(f"{out.name}.train_*_to_*.log"):
        if found := CONTINUATION_LOG.fullmatch(log.name[len(out.name) :]):
            continued.append((log, int(found["first"])))
    return [(out.with_suffix(".train.log"), 0), *sorted(continued, key=lambda pair: pair[1])]


def evaluate(model: Path, args, out: Path) -> dict:
    """Success per task of one checkpoint (kept if its eval_info.json is there)."""
    info_path = out / "eval_info.json"
    if not info_path.exists():
        batch = min(10, args.episodes)
        run(lerobot_eval_args(model, args.world, "all", args.episodes, batch, out, args.seed), out.with_suffix(".log"))
    tasks = parse_eval_info(json.loads(info_path.read_text()))["tasks"]
    return {task: 100.0 * value["success"] for task, value in tasks.items()}


def curve(method: str, args) -> list[dict]:
    """Train ``method`` once and score each of its checkpoints."""
    run_dir = args.out / method
    l1 = train(method, args, run_dir)
    windows = trained_windows_per_frame(checkpoint(run_dir, args.steps, args.steps))
    points = []
    for step in range(args.every, args.steps + 1, args.every):
        tasks = evaluate(checkpoint(run_dir, step, args.steps), args, args.out / f"{method}_eval_{step}")
        success = sum(tasks.values()) / len(tasks)
        samples = step * args.batch_size * windows
        points.append({"step": step, "samples": samples, "success": success, "l1": l1.get(step), "tasks": tasks})
        print(f"{method} step {step} ({samples:,} samples): success {success:.1f} %, l1 {l1.get(step)}", flush=True)
    return points


def plot(curves: dict, reference: dict, path: Path) -> None:
    """Success and training L1 against samples; ``reference`` curves (another run's file) dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3.5))
    for style, group in (("-", curves), ("--", reference)):
        for method, points in group.items():
            samples = [p["samples"] for p in points]
            label = METHOD_NAMES.get(method, method) + (" (reference)" if style == "--" else "")
            (line,) = left.plot(samples, [p["success"] for p in points], style, marker="o", label=label)
            fitted = [(s, p["l1"]) for s, p in zip(samples, points, strict=True) if p.get("l1") is not None]
            if fitted:  # the method's colour from the success panel (Diffusion Policy logs no L1)
                right.plot(*zip(*fitted, strict=True), style, marker="o", color=line.get_color())
    left.set(xlabel="training samples", ylabel="success % (all tasks)", title="success")
    right.set(xlabel="training samples", ylabel="training L1 (normalised)", title="fit")
    left.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--world", default="block2d", choices=sorted(WORLDS))
    parser.add_argument("--dataset", type=Path, required=True)
    parser.add_argument("--repo-id", required=True)
    parser.add_argument("--methods", nargs="+", default=["plato", "play_lmp", "play_gcbc"])
    parser.add_argument("--steps", type=positive(int), default=3000)
    parser.add_argument("--every", type=positive(int), default=500)
    parser.add_argument("--batch-size", type=positive(int), default=16)
    parser.add_argument(
        "--windows-per-frame",
        type=positive(int),
        default=None,
        help="--policy.windows_per_frame of the play methods (default: the cpu preset's); gc_* always 1",
    )
    parser.add_argument(
        "--lr",
        type=positive(float),
        default=None,
        help="every method's lr (default: the cpu preset's; gc_*: their configs')",
    )
    parser.add_argument(
        "--episodes", type=positive(int), default=None, help="evaluation episodes per task (default: the cpu preset's)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--policy-flag", action="append", default=[], help="extra --policy.* flag, repeatable")
    parser.add_argument(
        "--reference", type=Path, help="a learning_curve.json whose curves are drawn dashed beside these"
    )
    parser.add_argument("--jobs", type=positive(int), default=1, help="methods trained at the same time")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    if args.steps < args.every or args.steps % args.every:
        parser.error(f"--steps ({args.steps}) must be a positive multiple of --every ({args.every})")
    if not (args.dataset / "meta" / "info.json").exists():
        parser.error(f"{args.dataset} is not a LeRobotDataset: pass plato-segment's --output")
    unknown = [method for method in args.methods if method not in METHODS]
    if unknown:
        parser.error(f"unknown methods {unknown}; choose from {list(METHODS)}")
    if args.reference is not None and not args.reference.is_file():
        parser.error(f"--reference {args.reference} does not exist: pass a learning_curve.json")
    args.episodes = args.episodes or preset_for("cpu", args.world).episodes_per_task
    return args


def main() -> None:
    args = parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        curves = dict(zip(args.methods, pool.map(lambda method: curve(method, args), args.methods), strict=True))
    reference = json.loads(args.reference.read_text())["curves"] if args.reference else {}
    settings = {k: str(v) for k, v in vars(args).items()}
    flags = {method: policy_flags(method, args) for method in args.methods}
    (args.out / "learning_curve.json").write_text(
        json.dumps({"args": settings, "policy_flags": flags, "curves": curves}, indent=2)
    )
    plot(curves, reference, args.out / "learning_curve.png")
    for method, points in curves.items():
        best = max(points, key=lambda p: p["success"])
        print(f"{method}: best {best['success']:.1f} % at {best['samples']:,} samples (step {best['step']})")
    print(f"-> {args.out / 'learning_curve.json'}, {args.out / 'learning_curve.png'}")


if __name__ == "__main__":
    main()
