"""Throughput of the segmentation transform (``plato-segment``).

Two figures:

* **transform**: the pure numpy core (smoothing, interaction tuples, per-frame columns, goal
  sampling and gather, false-contact injection, motion contact) on a synthetic concatenated
  dataset held in memory; no disk I/O. Target: >= 1 M frames/s.
* **end to end**: ``plato-segment`` on a synthetic raw LeRobotDataset on disk: load, segment,
  copy with LeRobot's ``add_features``, per-episode stats, write.

Run: ``python benchmarks/bench_segment.py [--frames 5000000] [--e2e-frames 100000]``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

EPISODE_LENGTH = 400  # ~40 s of play at 10 Hz, a typical scripted episode


def synthetic_play(n_frames: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Raw contact, object state and offsets with play-like statistics (~1 contact per 6 s)."""
    offsets = np.arange(0, n_frames + 1, EPISODE_LENGTH)
    if offsets[-1] != n_frames:
        offsets = np.append(offsets, n_frames)
    # Alternating off/on stretches with geometric lengths (mean 45 off, 15 on).
    lengths = np.stack([rng.geometric(1 / 45, n_frames // 30 + 1), rng.geometric(1 / 15, n_frames // 30 + 1)], 1)
    on = np.repeat(np.tile([False, True], len(lengths)), lengths.reshape(-1))[:n_frames]
    env_state = rng.standard_normal((n_frames, 8)).astype(np.float32)
    return on, env_state, offsets


def best_of(fn, repeats: int = 3) -> float:
    """Fastest wall time of ``repeats`` calls (the machine has 2 cores and neighbours)."""
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        fn()
        times.append(time.perf_counter() - started)
    return min(times)


def bench_transform(n_frames: int) -> None:
    from plato_lerobot.datasets import segment as seg

    rng = np.random.default_rng(0)
    contact, env_state, offsets = synthetic_play(n_frames, rng)
    params = seg.SegmentationParams()
    names = ["x", "y", "vx", "vy", "angle", "angular_velocity", "width", "height"]

    def full_transform(percent: float = 0.0) -> None:
        noisy, _ = seg.inject_false_contacts(contact, offsets, percent, params, np.random.default_rng(1))
        result = seg.segment(noisy, offsets, params, np.random.default_rng(2))
        seg.check_interactions(result, offsets, params)
        env_state[result.goal_index]  # the goal gather done by output_features

    stages = {
        "smooth_contact": lambda: seg.smooth_contact(contact, offsets),
        "segment (smooth+tuples+columns+goals)": lambda: seg.segment(contact, offsets, params, rng),
        "inject_false_contacts (8 %)": lambda: seg.inject_false_contacts(contact, offsets, 8, params, rng),
        "motion_contact": lambda: seg.motion_contact(env_state, offsets, 1.0, names),
        "full transform, no false contacts": full_transform,
        "full transform, 8 % false contacts": lambda: full_transform(8.0),
    }
    result = seg.segment(contact, offsets, params, rng)
    print(
        f"transform on {n_frames:,} in-memory frames, {len(offsets) - 1:,} episodes, "
        f"{len(result.interactions):,} interactions"
    )
    for name, fn in stages.items():
        seconds = best_of(fn)
        print(f"  {name:<40s} {n_frames / seconds / 1e6:8.1f} M frames/s  ({seconds * 1e3:7.1f} ms)")


def write_raw_dataset(root: Path, n_frames: int, rng: np.random.Generator) -> str:
    """A raw play LeRobotDataset, written a whole episode at a time through ``save_episode``."""
    from lerobot.datasets import LeRobotDataset

    from plato_lerobot.features import ACTION, CONTACT, OBS_ENV_STATE, OBS_STATE, scalar_feature, vector_feature

    features = {
        OBS_STATE: vector_feature(["x", "y", "vx", "vy", "grab"]),
        OBS_ENV_STATE: vector_feature(["x", "y", "vx", "vy", "angle", "angular_velocity", "width", "height"]),
        ACTION: vector_feature(["x", "y", "grab"]),
        CONTACT: scalar_feature("bool"),
    }
    contact, env_state, offsets = synthetic_play(n_frames, rng)
    repo_id = "bench/raw_play"
    dataset = LeRobotDataset.create(repo_id, fps=10, features=features, root=root, use_videos=False)
    try:
        for e in range(len(offsets) - 1):
            lo, hi = offsets[e], offsets[e + 1]
            n = int(hi - lo)
            dataset.save_episode(
                episode_data={
                    "size": n,
                    "task": ["push_left"] * n,
                    "episode_index": e,
                    "index": None,  # index and task_index are filled in by save_episode
                    "task_index": None,
                    "frame_index": np.arange(n),
                    "timestamp": (np.arange(n) / 10).astype(np.float32),
                    OBS_STATE: rng.standard_normal((n, 5)).astype(np.float32),
                    OBS_ENV_STATE: env_state[lo:hi],
                    ACTION: rng.standard_normal((n, 3)).astype(np.float32),
                    CONTACT: contact[lo:hi, None],
                }
            )
    finally:
        dataset.finalize()
    return repo_id


def bench_end_to_end(n_frames: int, workdir: Path) -> None:
    from plato_lerobot.scripts import plato_segment

    raw_root, out_root = workdir / "raw", workdir / "segmented"
    started = time.perf_counter()
    repo_id = write_raw_dataset(raw_root, n_frames, np.random.default_rng(0))
    print(f"(wrote the {n_frames:,}-frame raw dataset in {time.perf_counter() - started:.1f} s)")

    started = time.perf_counter()
    plato_segment.main(["--input", str(raw_root), "--input-repo-id", repo_id, "--output", str(out_root)])
    seconds = time.perf_counter() - started
    print(
        f"end to end (plato-segment main, load + transform + write + stats): "
        f"{n_frames / seconds:,.0f} frames/s ({seconds:.1f} s)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=5_000_000, help="frames for the in-memory transform")
    parser.add_argument("--e2e-frames", type=int, default=100_000, help="frames of the on-disk dataset")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-segment-") as tmp:
        os.environ.setdefault("HF_HUB_OFFLINE", "1")
        os.environ.setdefault("HF_LEROBOT_HOME", str(Path(tmp) / "lerobot"))
        os.environ.setdefault("HF_DATASETS_CACHE", str(Path(tmp) / "datasets"))
        bench_transform(args.frames)
        if args.e2e_frames:
            bench_end_to_end(args.e2e_frames, Path(tmp))


if __name__ == "__main__":
    main()
