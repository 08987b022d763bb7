"""``plato-segment``: raw play in, segmented play out (a new LeRobotDataset), with a summary and its card.

The transform is ``datasets/segment.py``; this command reads the input, checks it, segments it,
writes the output, prints what it found and pushes it to the Hub when asked.

Usage::

    plato-segment --input DIR --output DIR2 [--input-repo-id ID] [--output-repo-id ID2]
        [--max-interaction-length N] [--dilate-before 3 --dilate-after 2] [--seed 0]
        [--false-contact P] [--from-motion] [--object-noise-std S]
        [--plot-timeline EPISODE --plot-path timeline.png]
"""

from __future__ import annotations

import argparse
import logging
import shutil
import time
from pathlib import Path

import numpy as np
from lerobot.datasets import LeRobotDataset
from lerobot.utils.constants import HF_LEROBOT_HOME

from plato_lerobot.datasets.cards import write_card
from plato_lerobot.datasets.ffmpeg import note_missing_ffmpeg, quiet_missing_ffmpeg
from plato_lerobot.datasets.hub import HubUnreachableError, push_dataset, require_hub_token
from plato_lerobot.datasets.lock import DatasetLockedError, ensure_not_being_written, writer_lock
from plato_lerobot.datasets.segment import (
    MAX_INTERACTION_LENGTH_2D,
    MAX_INTERACTION_LENGTH_3D,
    SegmentationError,
    SegmentationParams,
    add_tracker_noise,
    check_interactions,
    inject_false_contacts,
    segment,
)
from plato_lerobot.datasets.segment_checks import (
    input_problem,
    missing_stats_message,
    output_problem,
    separation_problem,
)
from plato_lerobot.datasets.segment_io import (
    output_features,
    read_raw_play,
    require_finite,
    require_world_rate,
    tracked_contact,
    write_segmented,
)
from plato_lerobot.datasets.segment_report import plot_timeline, summary
from plato_lerobot.lifetime import follow_parent_from_env
from plato_lerobot.scripts.arguments import hub_repo_id
from plato_lerobot.worlds.registry import DEFAULT_MAX_INTERACTION_LENGTH, WORLDS, max_interaction_length


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="plato-segment",
        description="Segment raw play into PLATO interactions (contact smoothing of the released code) "
        "and write a new LeRobotDataset with per-frame phase, interaction ranges and goals.",
    )
    parser.add_argument("--input", type=Path, help="root folder of the raw play dataset")
    parser.add_argument(
        "--input-repo-id",
        type=hub_repo_id,
        help="repo id of the input: a Hub id without --input, else a label (default local/<folder>)",
    )
    parser.add_argument("--output", type=Path, help="root of the new dataset (default $HF_LEROBOT_HOME/<repo id>)")
    parser.add_argument(
        "--output-repo-id", type=hub_repo_id, help="repo id of the new dataset (default <input repo id>_segmented)"
    )
    parser.add_argument("--overwrite", action="store_true", help="replace an existing --output folder")
    parser.add_argument(
        "--max-interaction-length",
        type=int,
        default=None,
        help="drop smoothed runs longer than this many steps (default: the dataset's world's, from the world "
        f"registry: {MAX_INTERACTION_LENGTH_2D} for Block2D, {MAX_INTERACTION_LENGTH_3D} for the 3D worlds; "
        f"{DEFAULT_MAX_INTERACTION_LENGTH} for a dataset of no known world)",
    )
    parser.add_argument("--dilate-before", type=int, default=3, help="m_t looks this many steps back")
    parser.add_argument("--dilate-after", type=int, default=2, help="m_t looks this many steps ahead")
    parser.add_argument("--seed", type=int, default=0, help="seed of goal sampling and false contacts")
    parser.add_argument(
        "--goal-per-interaction",
        action="store_true",
        help="draw one goal per interaction, shared by its frames (default: one draw per frame)",
    )
    parser.add_argument(
        "--false-contact", type=float, default=0.0, metavar="P", help="make P %% of the interactions false contacts"
    )
    parser.add_argument(
        "--from-motion",
        action="store_true",
        help="no contact sensor: take contact from the robot's state and the tracked object state (the "
        "world's tracked_contact, docs/segmentation.md), not from the 'contact' column",
    )
    parser.add_argument(
        "--object-noise-std",
        type=float,
        default=0.0,
        metavar="S",
        help="tracker noise: add Gaussian noise of std S (px in Block2D, m in 3D) to the recorded object "
        "position before segmenting; the output holds the noisy state (and goals)",
    )
    parser.add_argument(
        "--object-angle-noise-std",
        type=float,
        default=0.0,
        metavar="A",
        help="... and of std A (rad) to its orientation",
    )
    parser.add_argument("--push-to-hub", action="store_true", help="upload the result with LeRobot's push_to_hub")
    parser.add_argument("--private", action="store_true", help="create the Hub repo as private")
    parser.add_argument("--plot-timeline", type=int, metavar="EPISODE", help="plot one episode's segmentation")
    parser.add_argument("--plot-path", type=Path, help="PNG path of the plot (default timeline_episode_<E>.png)")
    return parser


def resolve_paths(args: argparse.Namespace, parser: argparse.ArgumentParser) -> tuple[str, str, Path]:
    """Input repo id, output repo id and output root, with the defaults LeRobot users expect.

    Refuses (``parser.error``) before anything is loaded or deleted: the knobs must make sense,
    the input must be a dataset this machine can read (``input_problem``), the output must lie
    apart from it, and only ``--overwrite`` replaces an existing output, and only a dataset or
    an empty folder (``output_problem``).
    """
    if args.input is None and args.input_repo_id is None:
        parser.error("give --input DIR (a local dataset) or --input-repo-id ID (a Hub dataset)")
    if args.object_noise_std < 0 or args.object_angle_noise_std < 0:
        parser.error(
            f"--object-noise-std and --object-angle-noise-std are stds and must be >= 0, got "
            f"{args.object_noise_std} and {args.object_angle_noise_std}"
        )
    if args.dilate_before < 0 or args.dilate_after < 0:
        parser.error(
            f"--dilate-before and --dilate-after count steps of the dilation window and must be >= 0, "
            f"got {args.dilate_before} and {args.dilate_after}"
        )
    input_repo_id = args.input_repo_id or f"local/{args.input.resolve().name}"
    output_repo_id = args.output_repo_id or f"{input_repo_id}_segmented"
    output = (args.output or HF_LEROBOT_HOME / output_repo_id).resolve()
    input_root = args.input if args.input is not None else HF_LEROBOT_HOME / input_repo_id
    problems = (
        input_problem(args.input, input_repo_id),
        separation_problem(input_root, output),
        output_problem(output, args.overwrite),
    )
    for problem in problems:
        if problem:
            parser.error(problem)
    return input_repo_id, output_repo_id, output


def run(args: argparse.Namespace, input_repo_id: str, output_repo_id: str, output: Path) -> LeRobotDataset:
    """Load, segment, write and report; raises ``SegmentationError`` on unusable input."""
    started = time.perf_counter()
    dataset = LeRobotDataset(input_repo_id, root=args.input)
    if dataset.meta.video_keys:
        note_missing_ffmpeg("plato-segment")
    if dataset.meta.stats is None:  # a Hub download; local folders were checked by resolve_paths
        raise SegmentationError(missing_stats_message(dataset.root, input_repo_id, "the input"))
    raw = read_raw_play(dataset, args.from_motion)
    require_finite(dataset, raw)
    require_world_rate(dataset)
    plot_episode = None
    if args.plot_timeline is not None:
        matches = np.flatnonzero(raw.episode_index == args.plot_timeline)
        if not len(matches):
            raise SegmentationError(f"--plot-timeline {args.plot_timeline}: no such episode")
        plot_episode = int(matches[0])
    if args.max_interaction_length is None:  # the dataset's world's default (its robot_type names the world)
        args.max_interaction_length = max_interaction_length(dataset.meta.robot_type)
    params = SegmentationParams(args.dilate_before, args.dilate_after, args.max_interaction_length)
    rng = np.random.default_rng(args.seed)

    transform_started = time.perf_counter()
    noisy = args.object_noise_std > 0 or args.object_angle_noise_std > 0
    if noisy and dataset.meta.robot_type not in WORLDS:
        raise SegmentationError(
            f"--object-noise-std needs the world's state layout, but this dataset's robot_type "
            f"{dataset.meta.robot_type!r} (meta/info.json) is none of {sorted(WORLDS)}"
        )
    if noisy:
        raw.env_state = add_tracker_noise(
            raw.env_state,
            dataset.meta.robot_type,
            args.object_noise_std,
            args.object_angle_noise_std,
            np.random.default_rng([args.seed, 1]),
        )
    contact = tracked_contact(raw, dataset.meta.robot_type) if args.from_motion else raw.contact
    contact, n_false = inject_false_contacts(contact, raw.offsets, args.false_contact, params, rng)
    result = segment(contact, raw.offsets, params, rng, args.goal_per_interaction)
    check_interactions(result, raw.offsets, params, source="tracked" if args.from_motion else "contact")
    columns = output_features(result, raw, noisy)
    transform_s = time.perf_counter() - transform_started

    if output.exists():  # a dataset or an empty folder, and --overwrite: checked by resolve_paths
        shutil.rmtree(output)
    new = write_segmented(dataset, columns, raw, output, output_repo_id)
    total_s = time.perf_counter() - started
    n_frames = int(raw.offsets[-1])
    print(f"plato-segment: {input_repo_id} -> {output_repo_id} at {output}")
    stats_text = summary(result, raw.offsets, params, n_false, raw.task)
    print(stats_text)
    print(
        f"throughput: transform {n_frames / transform_s:,.0f} frames/s ({transform_s:.3f} s), "
        f"end to end {n_frames / total_s:,.0f} frames/s ({total_s:.1f} s)"
    )
    if plot_episode is not None:
        path = args.plot_path or Path(f"timeline_episode_{args.plot_timeline}.png")
        plot_timeline(result, raw.contact, raw.offsets, plot_episode, path)
        print(f"timeline of episode {args.plot_timeline} written to {path}")
    world = dataset.meta.robot_type or "unknown"
    body = card_body(args, input_repo_id, new, stats_text)
    write_card(new, world, body)
    if args.push_to_hub:
        push_dataset(new, world, card_body(args, input_repo_id, new, stats_text, hub=True), body, private=args.private)
    return new


def card_body(
    args: argparse.Namespace, input_repo_id: str, dataset: LeRobotDataset, stats_text: str, hub: bool = False
) -> str:
    """What the transform did, for the dataset card; ``hub`` trains from the repo id (no local folder)."""
    root = "" if hub else f" --dataset.root={dataset.root}"
    source = (
        "the robot's state and the tracked object state (`--from-motion`)"
        if args.from_motion
        else "the recorded `contact` signal"
    )
    if args.object_noise_std or args.object_angle_noise_std:
        source += (
            f", after adding tracker noise to the object state (std {args.object_noise_std:g} in position, "
            f"{args.object_angle_noise_std:g} rad in orientation)"
        )
    return "\n".join(
        [
            "## This dataset",
            f"Segmented play, made by `plato-segment` from `{input_repo_id}` using {source}: contact dilated over "
            f"[t-{args.dilate_before}, t+{args.dilate_after}], runs longer than {args.max_interaction_length} steps dropped, "
            f"goals sampled from each interaction's post-interaction (seed {args.seed}), "
            f"{args.false_contact:g} % injected false contacts.",
            "",
            "```text",
            stats_text,
            "```",
            "",
            "## Train on it",
            "```bash",
            f"lerobot-train --policy.type=plato --dataset.repo_id={dataset.repo_id}{root} --policy.push_to_hub=false",
            "```",
        ]
    )


def main(argv: list[str] | None = None) -> None:
    parser = build_parser()
    args = parser.parse_args(argv)
    follow_parent_from_env()  # started by plato-benchmark: stop when it dies
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(message)s")
    quiet_missing_ffmpeg()  # LeRobot's ~100-line torchcodec warning per dataset opened, when FFmpeg is missing
    input_repo_id, output_repo_id, output = resolve_paths(args, parser)
    input_root = args.input if args.input is not None else HF_LEROBOT_HOME / input_repo_id
    try:
        if args.push_to_hub:
            require_hub_token()  # before the work, not after it
        ensure_not_being_written(input_root, "segment it")  # a recording in progress is not a dataset yet
        with writer_lock(output, "rerun plato-segment"):  # one writer per root, as plato-record
            run(args, input_repo_id, output_repo_id, output)
    except (SegmentationError, DatasetLockedError, HubUnreachableError) as error:
        parser.exit(2, f"plato-segment: error: {error}\n")


if __name__ == "__main__":
    main()
