"""plato-diagnose: measure what a trained play policy does in its world, instead of guessing.

For a checkpoint (and optionally its training dataset) it reports, per task of its world (every
world: distances in px in Block2D, in mm in the Panda worlds, where "the robot" is the end-effector):

* success with the prior's z (what ``lerobot-eval`` measures) and, for PLATO / Play-LMP, with
  the posterior's z of the goal demonstration: a large gap means a weak prior, two low numbers a
  policy that cannot act even on a good plan;
* the first waypoint's distance to the goal demo's first waypoint, and to the robot: a copycat
  policy predicts its own position at a start at rest, where the demo's first target (object +
  offset) is far away;
* the mean robot speed of the rollouts next to the goal demos': a policy that barely moves shows
  here first; and its speed over the first 5 frames in contact with the object: a push that meets a
  tall Block2D block at half the demos' speed slides it instead of tipping it; and its slowest speed
  over the 5 frames before that contact: the scripted reach stops by the object and then strikes,
  a policy that blends the reach into the push glides in at its cruising speed;
* where the object went: its closest approach to the goal, and how far it went past the goal along
  the start -> goal line (negative: it stopped short): a lift that overshoots the goal height and
  one that never leaves the surface fail alike, and these tell them apart;

and, from the dataset, the normalised L1 of the "copy" baseline (the previous action held), the
floor a learned policy's training L1 must beat by a wide margin to have learned anything but
copying, and the fit by kind of frame: the policy's first action from a fresh state (as at an
evaluation start or a re-plan) on training frames that start a stage at rest, wait at rest,
touch the object, or move freely, with the goal of the frame's interaction, next to the error
of "stay where you are". The world is the checkpoint's (``--world`` where two worlds share a
layout, as Block3D-Flat and Block3D-Platforms do). Usage::

    plato-diagnose --checkpoint outputs/plato/checkpoints/last/pretrained_model \\
        --dataset data/block2d_play_segmented --episodes 10 --output outputs/plato_diagnose.json"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from plato_lerobot import features as F
from plato_lerobot.benchmark.diagnostics import (
    RobotAxes,
    copy_baseline_l1,
    diagnose,
    fit_by_frame_kind,
    load_policy,
    print_report,
)
from plato_lerobot.lifetime import follow_parent_from_env
from plato_lerobot.policies.common.config import TEST_TIME_FIELDS
from plato_lerobot.worlds.registry import WORLDS


def checkpoint_world(checkpoint: str, asked: str | None) -> tuple[str | None, str | None]:
    """The world to diagnose in, or None and the problem: the checkpoint's, or ``asked`` where its
    layout is several worlds' (Block3D-Flat and Block3D-Platforms share one)."""
    from plato_lerobot.policies.common.checkpoint_check import inspect_checkpoint

    checked = inspect_checkpoint(checkpoint, world=asked)  # read as data: nothing of it runs yet
    if not checked.ok:
        return None, "; ".join(checked.problems)
    if asked is not None:
        return asked, None
    worlds = checked.worlds
    if len(worlds) == 1:
        return worlds[0], None
    if not worlds:
        return None, "trained on a layout no PLATO world has"
    return None, f"trained on play that {' and '.join(worlds)} share: pass --world {' or --world '.join(worlds)}"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="plato-diagnose", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--checkpoint", required=True, help="a pretrained_model folder")
    parser.add_argument("--world", choices=sorted(WORLDS), help="the world to roll out in (default: the checkpoint's)")
    parser.add_argument("--dataset", type=Path, help="the training dataset's root, for the copy baseline")
    parser.add_argument("--tasks", default="all", help="comma-separated tasks of the world, or all")
    parser.add_argument("--episodes", type=int, default=10, help="episodes per task")
    parser.add_argument("--output", type=Path, help="write the report as JSON here")
    for field in TEST_TIME_FIELDS:  # lerobot-eval's own flags, so a diagnosis acts as the evaluation did
        parser.add_argument(f"--policy.{field}", dest=field, type=int, help=f"override the checkpoint's {field}")
    args = parser.parse_args(argv)
    follow_parent_from_env()  # started by plato-benchmark: stop when it dies
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    if bad := [f"--policy.{f}" for f in TEST_TIME_FIELDS if getattr(args, f) is not None and getattr(args, f) < 1]:
        parser.error(f"{' and '.join(bad)} must be >= 1 (steps between re-plans or GRU resets)")
    if not (Path(args.checkpoint) / "config.json").exists():
        parser.error(
            f"{args.checkpoint} has no config.json: pass a checkpoint's pretrained_model folder, "
            "e.g. outputs/plato/checkpoints/last/pretrained_model"
        )
    if args.dataset is not None and not (args.dataset / "meta" / "stats.json").exists():
        parser.error(
            f"{args.dataset} is not a LeRobotDataset with statistics (no meta/stats.json): pass the "
            "segmented play the checkpoint was trained on (plato-segment's --output)"
        )
    world, problem = checkpoint_world(args.checkpoint, args.world)
    if world is None:
        parser.error(f"{args.checkpoint}: {problem}")
    spec = WORLDS[world]
    known = list(spec.tasks())
    tasks = known if args.tasks == "all" else args.tasks.split(",")
    if unknown := [task for task in tasks if task not in known]:
        parser.error(f"unknown {spec.title} tasks {unknown}; choose from {known}")
    if args.dataset is not None:
        from plato_lerobot.policies.common.world_layout import dataset_has_layout, known_layouts

        names = json.loads((args.dataset / "meta" / "info.json").read_text())["features"]
        if F.OBS_GOAL not in names or F.CONTACT_SMOOTHED not in names:
            parser.error(
                f"{args.dataset} is not segmented: run `plato-segment --input {args.dataset} --output <new root>`"
            )
        layout = next(layout for layout in known_layouts() if layout.world == world)
        if not dataset_has_layout(names, layout):
            parser.error(
                f"{args.dataset} is not {spec.title} play (its {F.OBS_STATE} / {F.OBS_ENV_STATE} are not "
                f"{spec.title}'s): pass the {spec.title} play the checkpoint was trained on"
            )
    torch.set_num_threads(1)
    axes = RobotAxes.of(spec)
    loaded = load_policy(args.checkpoint)
    for field in TEST_TIME_FIELDS:
        if getattr(args, field) is not None:
            setattr(loaded[0].config, field, getattr(args, field))
    report = diagnose(axes, args.checkpoint, loaded, tasks, args.episodes)
    if args.dataset is not None:
        report["copy_baseline_l1"] = copy_baseline_l1(args.dataset)
        report["fit_by_frame_kind"] = fit_by_frame_kind(axes, *loaded, args.dataset)
    print_report(report)
    if args.output:
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(json.dumps(report, indent=2))
        print(f"report: {args.output}")


if __name__ == "__main__":
    main()
