"""Same-seed identity check for refactors of the worlds.

Records, with whatever code is on ``PYTHONPATH``, a small same-seed play dataset per world kind
(``plato-record``), every task's goal demo after ``reset(seed)`` and a replay of it (every
observation, reward, flag and info value), and saves them as ``.npz`` under ``OUT``. ``compare``
then checks two such folders are identical, exactly (every parquet column, frame for frame, with
numpy; every goal demo and replay array).

    # with the code before the change
    python benchmarks/world_identity.py capture /tmp/before
    # with the code after it
    python benchmarks/world_identity.py capture /tmp/after
    python benchmarks/world_identity.py compare /tmp/before /tmp/after

Only public entry points are used (the ``plato-record`` command, ``gym.make``), so the
same script runs on both sides of a refactor.
"""

from __future__ import annotations

import argparse
import contextlib
import subprocess
import sys
from pathlib import Path

import numpy as np

# (world, episodes, seed) of the play recordings
RECORDINGS = [
    ("block2d", 5, 3),
    ("block3d_flat", 2, 3),
    ("block3d_platforms", 1, 3),
    ("mug3d_platforms", 1, 3),
    ("playroom3d", 1, 3),
]
GOAL_SEEDS = {
    "block2d": (0, 1),
    "block3d_flat": (0,),
    "block3d_platforms": (0,),
    "mug3d_platforms": (0,),
    "playroom3d": (0,),
}
GYM_IDS = {
    "block2d": "plato/Block2D-v0",
    "block3d_flat": "plato/Block3D-Flat-v0",
    "block3d_platforms": "plato/Block3D-Platforms-v0",
    "mug3d_platforms": "plato/Mug3D-Platforms-v0",
    "playroom3d": "plato/Playroom3D-v0",
}


def _dataset_arrays(root: Path) -> dict[str, np.ndarray]:
    import pyarrow.parquet as pq

    files = sorted((root / "data").rglob("*.parquet"))
    table = pq.read_table(files[0]) if len(files) == 1 else None
    if table is None:
        import pyarrow as pa

        table = pa.concat_tables([pq.read_table(f) for f in files])
    out = {}
    tasks = sorted((root / "meta").glob("tasks*.parquet"))
    if tasks:
        frame = pq.read_table(tasks[0])
        for name in frame.column_names:
            out[f"meta/tasks/{name}"] = np.asarray(frame.column(name).to_pylist())
    for name in table.column_names:
        values = table.column(name).to_pylist()
        out[f"data/{name}"] = np.asarray(values)
    return out


def capture(out: Path, worlds: list[str]) -> None:
    import importlib

    import gymnasium as gym

    import plato_lerobot  # noqa: F401

    out.mkdir(parents=True, exist_ok=True)
    for world, episodes, seed in RECORDINGS:
        if world not in worlds:
            continue
        root = out / f"play_{world}"
        subprocess.run(
            [
                str(Path(sys.executable).parent / "plato-record"),
                "--world",
                world,
                "--episodes",
                str(episodes),
                "--seed",
                str(seed),
                "--root",
                str(root),
                "--repo-id",
                f"local/{world}_identity",
            ],
            check=True,
        )
        np.savez(out / f"play_{world}.npz", **_dataset_arrays(root))
        print(f"recorded {world}: {episodes} episodes, seed {seed}", flush=True)
    for world in worlds:
        tasks = list(
            importlib.import_module(gym.spec(GYM_IDS[world]).entry_point.split(":")[0]).TASKS
        )  # the world's module
        arrays = {}
        for task in tasks:
            env = gym.make(GYM_IDS[world], task=task)
            for seed in GOAL_SEEDS[world]:
                obs, info = env.reset(seed=seed)
                key = f"{task}/{seed}"
                arrays[f"{key}/goal_demo"] = np.asarray(env.unwrapped.goal_demo)
                for name, value in obs.items():
                    arrays[f"{key}/reset/{name}"] = np.asarray(value)
                steps = []
                for action in env.unwrapped.goal_demo:
                    obs, reward, terminated, truncated, info = env.step(action)
                    steps.append((obs, reward, terminated, truncated, info))
                    if terminated or truncated:
                        break
                for name in steps[0][0]:
                    arrays[f"{key}/replay/obs/{name}"] = np.stack([s[0][name] for s in steps])
                arrays[f"{key}/replay/reward"] = np.asarray([s[1] for s in steps], dtype=np.float64)
                arrays[f"{key}/replay/terminated"] = np.asarray([s[2] for s in steps])
                arrays[f"{key}/replay/truncated"] = np.asarray([s[3] for s in steps])
                for name in sorted(steps[-1][4]):
                    with contextlib.suppress(ValueError):
                        arrays[f"{key}/replay/info/{name}"] = np.asarray([np.asarray(s[4].get(name)) for s in steps])
            env.close()
        np.savez(out / f"goals_{world}.npz", **arrays)
        print(f"goal demos {world}: {len(tasks)} tasks x seeds {GOAL_SEEDS[world]}", flush=True)


def compare(before: Path, after: Path) -> int:
    failures = 0
    names = sorted(p.name for p in before.glob("*.npz"))
    if not names:
        print(f"nothing captured in {before}")
        return 1
    for name in names:
        failures_before = failures
        if not (after / name).exists():
            print(f"{name}: missing in {after}")
            failures += 1
            continue
        a, b = np.load(before / name, allow_pickle=True), np.load(after / name, allow_pickle=True)
        if sorted(a.files) != sorted(b.files):
            print(f"{name}: keys differ: {sorted(set(a.files) ^ set(b.files))}")
            failures += 1
        for key in sorted(set(a.files) & set(b.files)):
            x, y = a[key], b[key]
            same = (
                x.shape == y.shape
                and x.dtype == y.dtype
                and (np.array_equal(x, y, equal_nan=True) if x.dtype.kind in "fc" else np.array_equal(x, y))
            )
            if not same:
                print(f"{name}: {key} differs ({x.dtype}{x.shape} vs {y.dtype}{y.shape})")
                failures += 1
        frames = next((len(a[k]) for k in a.files if k.endswith("/frame_index")), None)
        print(
            f"{name}: {len(a.files)} arrays"
            + (f", {frames} frames" if frames is not None else "")
            + (" identical" if failures == failures_before else f" ({failures - failures_before} differ)")
        )
    print("IDENTICAL" if not failures else f"{failures} DIFFERENCES")
    return 1 if failures else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    cap = sub.add_parser("capture")
    cap.add_argument("out", type=Path)
    cap.add_argument("--worlds", nargs="+", default=list(GYM_IDS))
    cmp = sub.add_parser("compare")
    cmp.add_argument("before", type=Path)
    cmp.add_argument("after", type=Path)
    args = parser.parse_args(argv)
    if args.command == "capture":
        capture(args.out, args.worlds)
        return 0
    return compare(args.before, args.after)


if __name__ == "__main__":
    sys.exit(main())
