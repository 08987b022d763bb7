"""Parallel recording (``--workers``): one process per shard, each recording its share of the episode ids, merged by LeRobot's ``aggregate_datasets`` (also after Ctrl-C)."""

from __future__ import annotations

import multiprocessing as mp
import os
import queue as queue_lib
from collections.abc import Sequence
from pathlib import Path

from tqdm import tqdm

from plato_lerobot.datasets.ffmpeg import quiet_missing_ffmpeg
from plato_lerobot.datasets.lock import writer_lock
from plato_lerobot.datasets.record import RecordingStats, merge_shards, record_shard, shard_folder
from plato_lerobot.datasets.record_signals import forward_stop, stop_signals_as_flag
from plato_lerobot.lifetime import stop_with_parent


def _record_worker(kwargs: dict, queue, parent_pid: int) -> None:
    """Process entry point: record a shard, report its stats (or the error) to the parent."""
    stop_with_parent(parent_pid)
    import datasets

    datasets.disable_progress_bars()
    quiet_missing_ffmpeg()  # a spawned process starts with fresh logging
    try:
        with writer_lock(kwargs["root"]):  # held until this shard's files are closed, even if the parent died
            report = lambda saved: queue.put(("episode", kwargs["root"], saved))  # noqa: E731
            queue.put(("ok", kwargs["root"], record_shard(progress=False, on_episode=report, **kwargs)))
    except BaseException as error:  # noqa: BLE001  (reported to the parent, which decides)
        queue.put(("error", kwargs["root"], repr(error)))


def record_parallel(
    workers: int, root: Path, repo_id: str, episode_ids: Sequence[int], frame_budget, **kwargs
) -> RecordingStats:
    """Record shards in ``workers`` processes, then merge them (and any existing data) with LeRobot.

    Ctrl-C reaches the workers (the terminal signals the whole process group; a signal to this
    process alone is forwarded), each keeps its finished episodes, and the merge still runs.
    """
    shard_root = shard_folder(root)
    if shard_root.exists():
        raise FileExistsError(
            f"{shard_root} holds shards of an earlier recording that were not merged. Rerun with --resume, which "
            "repairs and merges them, or merge what you want to keep with `lerobot-edit-dataset --operation.type "
            "merge`, then remove the folder."
        )
    context = mp.get_context("spawn")
    queue, processes, stats = context.Queue(), [], RecordingStats()
    for w in range(workers):
        shard_kwargs = dict(
            kwargs,
            repo_id=f"{repo_id}_shard{w}",
            root=shard_root / f"shard-{w}",
            episode_ids=episode_ids[w::workers],
            frame_budget=None if frame_budget is None else -(-frame_budget // workers),
            resume=False,
        )
        process = context.Process(target=_record_worker, args=(shard_kwargs, queue, os.getpid()))
        process.start()
        processes.append(process)
    errors = collect_shard_results(processes, queue, stats, frame_budget or len(episode_ids), bool(frame_budget))
    with stop_signals_as_flag():  # the merge replaces root: it must not stop halfway
        merge_shards(root, repo_id, [shard_root / f"shard-{w}" for w in range(workers)], errors)
    if errors:
        print("Some workers failed; the episodes they finished were kept:\n  " + "\n  ".join(errors))
    return stats


def collect_shard_results(processes, queue, stats: RecordingStats, total: int, in_frames: bool) -> list[str]:
    """Wait for every worker (forwarding Ctrl-C / SIGTERM to them); add up their stats, return their errors.

    The bar counts the workers' saved episodes as they report them (``total`` frames, or episodes
    without a frame budget), so a two-hour recording shows its progress, not 0 of 2 shards."""
    errors, pending, saved = [], len(processes), RecordingStats()
    with (
        tqdm(total=total, desc=f"recording in {pending} processes", unit="frame" if in_frames else "episode") as bar,
        stop_signals_as_flag() as stop_requested,
    ):
        while pending:
            if stop_requested() and stats.stop_signal is None:
                stats.stop_signal = stop_requested.signal
                forward_stop(processes, stop_requested.signal)
            try:
                status, shard, result = queue.get(timeout=1.0)
            except queue_lib.Empty:
                if not any(process.is_alive() for process in processes):
                    errors.append(f"{pending} worker(s) exited without reporting (killed?)")
                    break
                continue
            if status == "episode":
                saved.add(result)
                bar.update(result.frames if in_frames else 1)
                bar.set_postfix(frames=saved.frames, interactions=saved.interactions, shards_left=pending)
                continue
            pending -= 1
            if status == "ok":
                stats.add(result)
            else:
                errors.append(f"{shard.name}: {result}")
    for process in processes:
        process.join()
    return errors


def clamp_workers(workers: int, episodes: int | None) -> int:
    """No more workers than episodes or cores: each extra one only costs a start-up (64 for 4 episodes
    were unfinished after 120 s)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    clamped = max(1, min(workers, cores, episodes or workers))
    if clamped < workers:
        print(
            f"note: --workers {workers} clamped to {clamped} ({cores} cores"
            + (f", {episodes} episodes" if episodes else "")
            + ")"
        )
    return clamped
