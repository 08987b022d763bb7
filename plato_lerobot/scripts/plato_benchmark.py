"""``plato-benchmark``: record -> segment -> lerobot-train (methods x seeds) -> lerobot-eval (all tasks)
-> results.md / results.csv / results.json, success_bars.png, latents_tsne.png and rollouts_plato.png.

    plato-benchmark --world block2d --preset smoke --output outputs/bench_smoke
    plato-benchmark --world block2d --preset cpu --output outputs/bench_cpu --background   # resumable
    plato-benchmark --world block2d --preset paper --output outputs/bench_paper --device cuda

Budgets override the preset: --steps, --batch-size, --hours-of-play, --episodes-per-task, --seeds 0 1 2,
--methods plato play_lmp play_gcbc plato_pre plato_r gc_act gc_diffusion, and --method-steps gc_act=900 for
one method's steps (an equal wall-clock budget, docs/benchmark.md). The play is segmented at contact unless
--segmentation motion (without the contact sensor, docs/segmentation.md); --false-contact P makes P % of the
interactions false (the paper's robustness ablation); --kind-weights tip=8 records play that draws the tip
primitive 8 times as often (plato-record --kind-weights). Rerunning the same command skips every
finished stage (data, each training, each evaluation) and resumes an interrupted training. A rerun with
other settings refuses, naming each difference: use another --output, or --redo train|eval|diagnose.
Ctrl-C stops every running command; rerun the same command to resume. One benchmark at a time per
--output: a second one refuses, naming the PID that runs there (the lock <output>.lock, beside the folder).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from plato_lerobot.benchmark import latents, pictures, results
from plato_lerobot.benchmark.presets import METHODS, PRESETS, Preset, preset_for
from plato_lerobot.benchmark.runner import (
    SEGMENTED_BEFORE,
    STAGE_KINDS,
    Benchmark,
    Interrupted,
    RunKey,
    StageFailedError,
    StageSettingsError,
    as_dict,
    read_json,
    setting_differences,
    stop_children,
    write_json,
)
from plato_lerobot.datasets.lock import DatasetLockedError, ensure_not_being_written, writer_lock
from plato_lerobot.play.demonstrator import check_kind_weights
from plato_lerobot.scripts.arguments import kind_weight, non_negative, positive
from plato_lerobot.worlds.registry import WORLDS, primitive_library

HELDOUT_SEED = 10_000
BUSY_FIX = "rerun the same command to resume it"  # the refusal when another benchmark runs in --output
BUSY_KEEPS = "its finished stages"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="plato-benchmark", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--world", default="block2d", choices=sorted(WORLDS))
    parser.add_argument("--preset", default="smoke", choices=sorted(PRESETS))
    parser.add_argument("--output", type=Path, required=True, help="benchmark folder (reused: finished stages kept)")
    parser.add_argument("--methods", nargs="+", choices=METHODS, help="default: the preset's")
    parser.add_argument("--seeds", nargs="+", type=int, help="training seeds (default: the preset's)")
    parser.add_argument("--steps", type=positive(int), help="training steps per run")
    parser.add_argument(
        "--method-steps",
        nargs="+",
        type=method_steps,
        metavar="METHOD=STEPS",
        help="training steps for single methods, overriding --steps (e.g. gc_act=900 "
        "gc_diffusion=1200 for an equal wall-clock budget)",
    )
    parser.add_argument("--batch-size", type=positive(int), help="training batch size")
    parser.add_argument("--hours-of-play", type=positive(float), help="hours of scripted play to record (10 Hz)")
    parser.add_argument("--episodes-per-task", type=positive(int), help="evaluation episodes per task and run")
    parser.add_argument("--eval-batch-size", type=positive(int), help="vectorised envs per lerobot-eval batch")
    parser.add_argument(
        "--diagnose-episodes",
        type=non_negative(int),
        help="plato-diagnose episodes per task and run (0: no diagnosis, the table first in a slow world)",
    )
    parser.add_argument("--device", help="cpu / cuda / mps (default: the preset's)")
    parser.add_argument(
        "--segmentation",
        choices=("contact", "motion"),
        help="how plato-segment finds interactions: the recorded contact sensor (default) or, "
        "'motion', the robot's state and the tracked object state (--from-motion, "
        "docs/segmentation.md)",
    )
    parser.add_argument(
        "--false-contact",
        type=percent,
        metavar="P",
        help="make P %% of the interactions false contacts (plato-segment --false-contact; the "
        "paper's robustness ablation)",
    )
    parser.add_argument(
        "--kind-weights",
        nargs="+",
        type=kind_weight,
        metavar="KIND=WEIGHT",
        help="record the play with these primitive kinds drawn this many times as often as the others "
        "(plato-record --kind-weights, e.g. tip=8)",
    )
    parser.add_argument("--jobs", type=positive(int), default=1, help="runs (train + eval) in parallel")
    parser.add_argument(
        "--redo",
        nargs="+",
        choices=STAGE_KINDS,
        default=(),
        help="replace the finished stages of these kinds that were made with other settings "
        "(train also redoes their evaluation and diagnosis); without it such a rerun refuses",
    )
    parser.add_argument("--no-tsne", action="store_true", help="skip the latent t-SNE figure")
    parser.add_argument(
        "--background", action="store_true", help="detach: run in the background, output to <output>/benchmark.log"
    )
    parser.add_argument("--quiet", action="store_true")
    return parser


def percent(text: str) -> float:
    """An argparse type: a percentage in [0, 100)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0 <= value < 100:
        raise argparse.ArgumentTypeError(f"must be in [0, 100), got {text}")
    return value


def method_steps(text: str) -> tuple[str, int]:
    """``METHOD=STEPS`` of --method-steps, checked."""
    method, _, steps = text.partition("=")
    if method not in METHODS or not steps.isdigit() or int(steps) < 1:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not METHOD=STEPS with METHOD one of {list(METHODS)} "
            f"and STEPS a positive integer (e.g. gc_act=900)"
        )
    return method, int(steps)


def resolve_preset(args: argparse.Namespace) -> Preset:
    preset = preset_for(args.preset, args.world).with_overrides(
        steps=args.steps,
        method_steps=tuple(args.method_steps) if args.method_steps else None,
        batch_size=args.batch_size,
        hours_of_play=args.hours_of_play,
        episodes_per_task=args.episodes_per_task,
        eval_batch_size=args.eval_batch_size,
        diagnose_episodes=args.diagnose_episodes,
        device=args.device,
        seeds=tuple(args.seeds) if args.seeds else None,
        methods=tuple(args.methods) if args.methods else None,
        segmentation=args.segmentation,
        false_contact=args.false_contact,
        kind_weights=tuple(sorted(dict(args.kind_weights).items())) if args.kind_weights else None,
    )
    return preset


def world_tasks(world: str) -> list[str]:
    """The paper's task columns where it has them (its order), else the world's tasks."""
    spec = WORLDS[world]
    return list(spec.paper.tasks) if spec.paper else list(spec.tasks())


def detach(argv: list[str], output: Path) -> None:
    """Run this command in a new session; refuse here, not in the log, when a benchmark runs in ``output``."""
    ensure_not_being_written(output, BUSY_FIX, BUSY_KEEPS)
    output.mkdir(parents=True, exist_ok=True)
    log = output / "benchmark.log"
    rest = [a for a in argv if a != "--background"]
    with open(log, "a") as handle:
        process = subprocess.Popen(
            [sys.executable, "-m", "plato_lerobot.scripts.plato_benchmark", *rest],
            stdout=handle,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            env={**os.environ, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1")},
        )
    print(
        f"plato-benchmark running in the background (pid {process.pid}); progress: tail -f {log}\n"
        f"Rerun the same command (without --background to watch) to resume after an interruption."
    )


def run_benchmark(
    world: str,
    preset: Preset,
    output: Path,
    jobs: int = 1,
    tsne: bool = True,
    quiet: bool = False,
    redo: tuple[str, ...] = (),
) -> dict:
    """The whole matrix; returns {"results": ..., "paths": {...}, "seconds": ...}."""
    started = time.perf_counter()
    bench = Benchmark(output, world, preset, quiet=quiet, redo=redo)
    say = bench.say
    previous = read_json(bench.out / "benchmark.json")
    if previous and previous.get("preset", {}).get("hours_of_play") != preset.hours_of_play:
        raise SystemExit(
            f"{output} holds a benchmark with {previous['preset']['hours_of_play']} h of play; "
            f"use another --output for {preset.hours_of_play} h."
        )
    made = {**SEGMENTED_BEFORE, **(previous or {}).get("preset", {})}
    wanted = {"segmentation": preset.segmentation, "false_contact": preset.false_contact}
    if previous and (differences := setting_differences(made, wanted)):
        raise SystemExit(f"{output} holds a benchmark segmented with {'; '.join(differences)}; use another --output.")
    # Seed-major order: an interrupted benchmark has every method at the first seeds, a comparable table.
    keys = [RunKey(m, s) for s in preset.seeds for m in preset.methods]
    bench.check_stages(keys)  # before anything runs: no stage made with other settings is kept under this label
    write_json(bench.out / "benchmark.json", {"world": world, "preset": as_dict(preset)})
    say(
        f"plato-benchmark: {world}, preset {preset.name} ({preset.description})\n"
        f"  methods {list(preset.methods)}, seeds {list(preset.seeds)}, {preset.hours_of_play} h of play "
        f"segmented by {preset.segmentation}, "
        f"{preset.episodes_per_task} episodes per task, output {bench.out}"
    )

    say("[data] training play")
    dataset = bench.play_data("play", preset.hours_of_play, seed=0)
    heldout = None
    latent_methods = [m for m in ("plato", "play_lmp") if m in preset.methods]
    if tsne and latent_methods:
        if preset.heldout_hours > 0:
            say("[data] held-out play for the latent t-SNE")
            heldout = bench.play_data("heldout", preset.heldout_hours, seed=HELDOUT_SEED)
        else:  # smoke: no held-out recording, the t-SNE shows the training play's interactions
            heldout = dataset

    trainings, evals, diagnoses = [], [], []

    def one(index_key):
        index, key = index_key
        say(f"[run {index + 1}/{len(keys)}] {key.name}")
        return bench.train(key, dataset), bench.evaluate(key), bench.diagnose(key)

    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        for trained, evaluated, diagnosed in pool.map(one, enumerate(keys)):
            trainings.append(trained)
            evals.append(evaluated)
            if diagnosed is not None:
                diagnoses.append(diagnosed)

    say("[results]")
    tasks = world_tasks(world)
    from plato_lerobot.benchmark.diagnostics import copy_baseline_l1

    table = results.aggregate(
        world, tasks, list(preset.methods), trainings, evals, as_dict(preset), copy_baseline_l1(dataset[0]), diagnoses
    )
    paths = results.write_all(table, bench.out)
    if "plato" in preset.methods:  # what PLATO does, from its first seed's evaluation videos
        eval_dir = bench.out / "runs" / "plato" / f"seed{preset.seeds[0]}" / "eval"
        if strip := pictures.rollout_strip(eval_dir, tasks, table["titles"], bench.out / "rollouts_plato.png"):
            paths["rollouts"] = strip
    if heldout is not None:
        checkpoints = {m: bench.checkpoint(RunKey(m, preset.seeds[0])) for m in latent_methods}
        figure = latents.latent_figure(
            checkpoints,
            heldout[0],
            bench.out / "latents_tsne.png",
            preset.tsne_points,
            which="held-out" if preset.heldout_hours > 0 else "training-play",
        )
        if figure:
            paths["tsne"] = figure
    seconds = time.perf_counter() - started
    write_json(
        bench.out / "benchmark.json",
        {"world": world, "preset": as_dict(preset), "seconds": seconds, "paths": {k: str(v) for k, v in paths.items()}},
    )
    return {"results": table, "paths": paths, "seconds": seconds}


def print_summary(outcome: dict) -> None:
    print("\n" + results.markdown(outcome["results"]))
    print("Files:")
    for name, path in outcome["paths"].items():
        print(f"  {name:<5} {path}")
    print(f"Done in {outcome['seconds'] / 60:.1f} min.")


def main(argv: list[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    preset = resolve_preset(args)
    if idle := [m for m, _ in preset.method_steps if m not in preset.methods]:
        build_parser().error(
            f"--method-steps names {idle}, which this run does not train (--methods {list(preset.methods)})"
        )
    try:
        check_kind_weights(args.world, primitive_library(args.world), dict(preset.kind_weights))
    except ValueError as error:
        build_parser().error(str(error))
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda signum, _frame: stop_children(signum))
    try:
        if args.background:
            detach(argv, args.output)
            return
        with writer_lock(args.output, BUSY_FIX, BUSY_KEEPS):  # two benchmarks in one folder overwrite each other
            outcome = run_benchmark(
                args.world,
                preset,
                args.output,
                jobs=args.jobs,
                tsne=not args.no_tsne,
                quiet=args.quiet,
                redo=tuple(args.redo),
            )
    except DatasetLockedError as error:
        print(f"plato-benchmark: {error}", file=sys.stderr)
        raise SystemExit(2) from None
    except Interrupted:
        print(
            "\nplato-benchmark interrupted: the running commands were stopped, every finished stage is kept; "
            "rerun the same command to resume.",
            file=sys.stderr,
        )
        raise SystemExit(130) from None
    except StageSettingsError as error:
        print(f"plato-benchmark: {error}", file=sys.stderr)
        raise SystemExit(2) from None
    except StageFailedError as error:
        print(
            f"\nplato-benchmark stopped: {error}\nFix it and rerun the same command: finished stages are kept.",
            file=sys.stderr,
        )
        raise SystemExit(1) from None
    print_summary(outcome)


if __name__ == "__main__":
    main()
