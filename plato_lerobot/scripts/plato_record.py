"""``plato-record``: play (scripted or keyboard) in a world, written as a LeRobotDataset v3.

    plato-record --world block2d --episodes 20 --root DIR --repo-id local/name --seed 0

Every frame holds the features of the data contract (README.md, 'Data contract'):
``observation.state``, ``observation.environment_state``, ``action`` (the waypoint), ``contact``
(raw interaction bit) and the primitive's name as LeRobot's ``task``; ``--video`` adds the rendered
frames as ``observation.image``.

Nothing recorded is lost: episodes are saved one by one and the dataset is finalised in a
``finally`` block, so Ctrl-C, SIGTERM or a crash leaves a loadable dataset with every finished
episode (only the episodes in progress are dropped), and ``--resume`` continues it. The files are
also closed every ``--close-every`` seconds, so a SIGKILL or a full disk loses at most the episodes
since the last close; ``--resume`` repairs such a tail first (``repair.py``). Episode ``i`` is
always played with seed ``seed + i`` and ``meta/plato_episode_ids.json`` lists the ids a dataset
holds, so a resumed or parallel (``--workers``) recording holds the same episodes as an
uninterrupted one. Workers record shards that LeRobot's own ``aggregate_datasets`` merges, also
after Ctrl-C."""

from __future__ import annotations

import argparse
import errno
import math
import shutil
import signal
import time
from pathlib import Path

from plato_lerobot import features as F
from plato_lerobot.datasets import episode_ids
from plato_lerobot.datasets.cards import write_card
from plato_lerobot.datasets.ffmpeg import note_missing_ffmpeg, quiet_missing_ffmpeg
from plato_lerobot.datasets.hub import HubUnreachableError, require_hub_token
from plato_lerobot.datasets.lock import DatasetLockedError, writer_lock
from plato_lerobot.datasets.record import (
    RecordingStats,
    check_resumable,
    episodes_to_record,
    record_shard,
    recorded_episode_ids,
    repair_for_resume,
)
from plato_lerobot.datasets.record_parallel import clamp_workers, record_parallel
from plato_lerobot.datasets.record_report import card_body, print_summary
from plato_lerobot.datasets.recording_settings import (
    RecordingSettingsError,
    check_resume,
    recording_settings,
)
from plato_lerobot.lifetime import follow_parent_from_env
from plato_lerobot.play.demonstrator import check_kind_weights
from plato_lerobot.play.keyboard_player import NoDisplayError, require_display
from plato_lerobot.scripts.arguments import hub_repo_id, kind_weight
from plato_lerobot.worlds import WORLDS  # importing the package registers the gym ids
from plato_lerobot.worlds.registry import primitive_library


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="plato-record", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--world", required=True, choices=sorted(WORLDS))
    parser.add_argument(
        "--source",
        choices=["scripted", "keyboard", "goal-demos"],
        default="scripted",
        help="scripted play, keyboard play, or 'goal-demos': every task's evaluation goal demos in "
        "turn (oracle data, one primitive per episode, to tell a data problem from a model one)",
    )
    budget = parser.add_mutually_exclusive_group()
    budget.add_argument("--episodes", type=int, help="number of episodes (in total, when resuming)")
    budget.add_argument("--hours", type=float, help="hours of play at 10 Hz instead of a number of episodes")
    parser.add_argument("--root", type=Path, required=True, help="dataset folder")
    parser.add_argument(
        "--repo-id", required=True, type=hub_repo_id, help="e.g. local/block2d_play or user/block2d_play"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=1, help="parallel recording processes (scripted play)")
    parser.add_argument("--resume", action="store_true", help="append to the dataset at --root")
    parser.add_argument("--video", action="store_true", help="also store rendered RGB frames as video")
    parser.add_argument("--max-episode-steps", type=int, default=2000, help="safety cap on one episode's length")
    parser.add_argument(
        "--close-every",
        type=float,
        default=60.0,
        metavar="SECONDS",
        help="close the data files this often (after the episode that crosses it): a SIGKILL or a "
        "full disk loses at most the episodes since the last close; --resume repairs the rest",
    )
    parser.add_argument(
        "--action-labels",
        choices=["phase", "carrot"],
        help="Block2D scripted play: 'phase' (default) records each stage's held target, 'carrot' the "
        "one-step waypoints of the released velocity profiles (an ablation; see docs/notes.md)",
    )
    parser.add_argument(
        "--kind-weights",
        nargs="+",
        type=kind_weight,
        metavar="KIND=WEIGHT",
        help="scripted play: draw these primitive kinds this many times as often as the others when they "
        "are feasible (e.g. tip=8, the released --oversample_tip); default: every feasible kind alike",
    )
    parser.add_argument(
        "--yaw-range",
        choices=["full", "subset"],
        default=None,
        help="mug3d_platforms: initial mug yaw in [-pi, pi) (full, default) or [-pi/4, pi/4] "
        "(subset: the paper's (S) training cut)",
    )
    parser.add_argument("--push-to-hub", action="store_true", help="upload with LeRobot's push_to_hub when done")
    parser.add_argument("--private", action="store_true", help="create the Hub repo as private")
    args = parser.parse_args(argv)
    if args.episodes is None and args.hours is None:
        args.episodes = 20
    if args.source == "keyboard" and args.workers != 1:
        parser.error("keyboard play has one player: use --workers 1")
    if args.yaw_range and args.world != "mug3d_platforms":
        parser.error(f"--yaw-range is a Mug3D-Platforms option; {args.world!r} has no mug")
    if args.action_labels and (args.world != "block2d" or args.source != "scripted"):
        parser.error(
            "--action-labels applies to scripted Block2D play only (the 3D primitives always record phase targets)"
        )
    if args.kind_weights:
        if args.source != "scripted":
            parser.error("--kind-weights weighs the scripted demonstrator's primitives: use it with --source scripted")
        args.kind_weights = dict(args.kind_weights)
        try:
            check_kind_weights(args.world, primitive_library(args.world), args.kind_weights)
        except ValueError as error:
            parser.error(str(error))
    if args.world == "block2d" and args.source == "scripted" and args.action_labels is None:
        args.action_labels = "phase"
    if args.workers < 1 or (args.episodes is not None and args.episodes < 1):
        parser.error("--workers and --episodes must be positive")
    if args.hours is not None and not args.hours * 3600 * F.FPS >= 1:  # `not >=` also catches nan
        parser.error(
            f"--hours must cover at least one frame at {F.FPS} Hz (>= {1 / (3600 * F.FPS):.1e}), got {args.hours}"
        )
    if args.hours is not None and not math.isfinite(args.hours):
        parser.error(f"--hours must be a finite number of hours, got {args.hours}")
    if args.workers > 1:
        args.workers = clamp_workers(args.workers, args.episodes)
    if not args.close_every > 0:
        parser.error(f"--close-every must be a positive number of seconds, got {args.close_every}")
    if args.max_episode_steps < 1:
        parser.error(f"--max-episode-steps must be at least 1 (frames per episode), got {args.max_episode_steps}")
    return args


DISK_FULL = (errno.ENOSPC, errno.EFBIG, errno.EDQUOT)  # no space, a file-size limit (ulimit -f), a quota


DISK_FULL_TEXT = ("No space left on device", "File too large", "Disk quota exceeded")  # pyarrow's IOError text


def disk_full_cause(error: BaseException | None) -> OSError | None:
    """The full-disk or file-size-limit error behind ``error``, if any: LeRobot, reopening the damaged file
    in a ``finally``, often raises ``DatasetGenerationError`` on top of it."""
    while error is not None:
        if isinstance(error, OSError) and (error.errno in DISK_FULL or any(t in str(error) for t in DISK_FULL_TEXT)):
            return error
        error = error.__cause__ or error.__context__
    return None


def root_before(root: Path) -> str | None:
    """ "absent" or "empty" when everything at ``root`` after this run will be this run's; else None."""
    if not root.exists():
        return "absent"
    return "empty" if root.is_dir() and not any(root.iterdir()) else None


def nothing_recorded(root: Path, stats: RecordingStats, before: str | None) -> SystemExit:
    """The exit for a run that saved no episode, leaving ``root`` as it found it (``root_before``).

    A dataset without episodes cannot be loaded: LeRobot would take it for a Hub dataset and end
    in an offline / not-found error, and the next run would refuse the folder as taken.
    """
    if before and root.exists():
        shutil.rmtree(root)  # only what this run created
        if before == "empty":
            root.mkdir()
    why = (
        "interrupted before the first episode finished"
        if stats.interrupted
        else "no episode produced a frame (keyboard play quit at once, or every episode ended at its first step)"
    )
    print(f"Nothing was recorded: {why}; {root} is left as it was.")
    return SystemExit(exit_code(stats) if stats.interrupted else 1)


def exit_code(stats: RecordingStats) -> int:
    """128 + the stop signal, as a shell reports a process it stopped (130 Ctrl-C, 143 SIGTERM)."""
    return 128 + int(stats.stop_signal)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    follow_parent_from_env()  # started by plato-benchmark: stop when it dies
    import datasets

    datasets.disable_progress_bars()  # one bar per saved episode would bury ours
    quiet_missing_ffmpeg()  # LeRobot's ~100-line torchcodec warning per dataset opened, when FFmpeg is missing
    if args.video:
        note_missing_ffmpeg("plato-record")  # one line instead
    try:
        record_checked(args)
    except USER_ERRORS as error:  # the cause and its fix, in one line: no traceback
        raise SystemExit(f"plato-record: error: {error}") from None


# What a user can cause and fix (their messages name the fix); anything else is a bug and keeps its traceback.
USER_ERRORS = (
    FileExistsError,
    episode_ids.EpisodeIdsError,
    RecordingSettingsError,
    DatasetLockedError,
    HubUnreachableError,
    NoDisplayError,
)


def record_checked(args: argparse.Namespace) -> None:
    """Check what can be checked before any work, then record holding the root's writer lock."""
    if args.push_to_hub:
        require_hub_token()  # before recording, not after an hour of it
    if args.source == "keyboard":
        require_display()  # before the dataset is created, not after 2,000 idle frames
    frame_budget = None if args.hours is None else int(args.hours * 3600 * F.FPS)
    with writer_lock(args.root, "rerun with --resume"):  # one writer per root: a second one refuses, naming the PID
        try:
            record_locked(args, frame_budget)
        except Exception as raised:
            if (error := disk_full_cause(raised)) is None:
                raise
            raise SystemExit(
                f"plato-record: {error.strerror or error} while writing {args.root} ({error.filename or 'a data file'}): the "
                f"episodes since the last close are lost (the files are closed every --close-every "
                f"{args.close_every:g} s), every earlier one is kept. Free space (or raise the file-size limit), then "
                "rerun the same command with --resume: it repairs the unreadable tail and records the rest."
            ) from None


def record_locked(args: argparse.Namespace, frame_budget: int | None) -> None:
    """plato-record's work while it holds the root's writer lock."""
    before = root_before(args.root)
    settings = recording_settings(
        args.world, args.source, args.action_labels, args.yaw_range, args.video, F.FPS, args.kind_weights
    )
    if (args.root / "meta" / "info.json").exists() and not args.resume:
        raise FileExistsError(
            f"{args.root} already holds a dataset. Pass --resume to append to it, or choose another --root."
        )
    if args.resume:
        repair_for_resume(args.root, args.repo_id)
        check_resumable(args.root, args.seed)
        if note := check_resume(args.root, settings):
            print(f"note: {note}")
    episode_ids = episodes_to_record(args.root, args.resume, args.episodes if frame_budget is None else None)
    world_kwargs = {"yaw_range": args.yaw_range} if args.yaw_range else None
    card = (args.world, args.source, args.seed)
    card_options = {
        "action_labels": args.action_labels,
        "kind_weights": args.kind_weights,
        "world_kwargs": world_kwargs,
    }
    common = {
        "world": args.world,
        "source": args.source,
        "seed": args.seed,
        "video": args.video,
        "max_episode_steps": args.max_episode_steps,
        "action_labels": args.action_labels,
        "kind_weights": args.kind_weights,
        "close_every": args.close_every,
        "world_kwargs": world_kwargs,
        "settings": settings,
    }
    start = time.perf_counter()
    if args.workers == 1:
        stats = record_shard(
            repo_id=args.repo_id,
            root=args.root,
            episode_ids=episode_ids,
            frame_budget=frame_budget,
            resume=args.resume,
            **common,
        )
    else:
        stats = record_parallel(args.workers, args.root, args.repo_id, episode_ids, frame_budget, **common)
    if not recorded_episode_ids(args.root):
        raise nothing_recorded(args.root, stats, before)

    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset(args.repo_id, root=args.root)
    write_card(dataset, args.world, card_body(*card, dataset, **card_options))
    print_summary(stats, dataset, time.perf_counter() - start)
    if stats.interrupted:
        print(
            f"Interrupted by {signal.Signals(stats.stop_signal).name}: every finished episode is saved; "
            "rerun the same command with --resume to record the rest."
        )
        raise SystemExit(exit_code(stats))
    if args.push_to_hub:
        from plato_lerobot.datasets.hub import push_dataset

        push_dataset(
            dataset,
            args.world,
            card_body(*card, dataset, hub=True, **card_options),
            card_body(*card, dataset, **card_options),
            private=args.private,
        )


if __name__ == "__main__":
    main()
