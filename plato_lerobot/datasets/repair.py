"""Repairing the tail of a recording that was killed (SIGKILL, power loss, full disk).

A LeRobotDataset v3 keeps its data and episode-metadata parquet files open while episodes are
appended; a file gets its footer only when it is closed, while ``meta/info.json`` and
``meta/stats.json`` are rewritten after every episode. A process killed outright therefore
leaves ``info.json`` counting episodes whose rows sit in footer-less files ("Parquet magic bytes
not found"), and LeRobot cannot open the dataset at all. ``plato-record`` closes its files at
intervals (``--close-every``), so everything up to the last close is intact; ``repair_tail``
truncates the dataset to its last readable episode: it keeps the longest prefix of episodes
whose metadata row and data rows can both be read, deletes or trims the files past it, and
rewrites ``info.json`` (totals), ``stats.json`` (aggregated from the kept episodes' own stats)
and the plato episode ids to match.

Video files of ``--video`` recordings are not checked: a kill can cut an mp4 as well, which
LeRobot reports when it decodes that episode.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

INFO = Path("meta") / "info.json"
EPISODES_DIR = Path("meta") / "episodes"
DATA_DIR = Path("data")


@dataclass
class Repair:
    """What ``repair_tail`` changed; empty when the dataset was intact."""

    kept_episodes: int
    dropped_episodes: int = 0  # episodes info.json counted that could not be kept
    dropped_frames: int = 0
    removed_files: list[str] = field(default_factory=list)
    trimmed_files: list[str] = field(default_factory=list)

    @property
    def changed(self) -> bool:
        return bool(self.dropped_episodes or self.removed_files or self.trimmed_files)

    def describe(self, root: Path) -> str:
        first = self.kept_episodes
        episodes = (
            f"episodes {first}..{first + self.dropped_episodes - 1}"
            if self.dropped_episodes > 1
            else f"episode {first}"
            if self.dropped_episodes
            else "no episode"
        )
        files = [f"removed {name}" for name in self.removed_files] + [f"trimmed {name}" for name in self.trimmed_files]
        return (
            f"Repaired {root}: dropped {episodes} ({self.dropped_frames} frames) that a killed recording "
            f"left in unclosed files; kept {self.kept_episodes} episodes.\n  " + "\n  ".join(files)
        )


def read_table(path: Path) -> pa.Table | None:
    """The whole parquet file, or None when it cannot be read (no footer, cut short)."""
    try:
        return pq.read_table(path)
    except (OSError, ValueError, pa.ArrowException):
        return None


def readable_rows(path: Path) -> int | None:
    """Rows of a parquet file whose footer is there (None without one)."""
    try:
        return pq.read_metadata(path).num_rows
    except (OSError, ValueError, pa.ArrowException):
        return None


def episode_rows(root: Path) -> tuple[dict[int, dict], dict[Path, pa.Table | None]]:
    """Readable episode-metadata rows by episode index, and every episodes file's table (None: unreadable)."""
    tables = {path: read_table(path) for path in sorted((root / EPISODES_DIR).glob("*/*.parquet"))}
    rows: dict[int, dict] = {}
    for table in tables.values():
        if table is not None:
            for row in table.to_pylist():
                rows[int(row["episode_index"])] = row
    return rows, tables


def data_path(root: Path, info: dict, row: dict) -> Path:
    return root / info["data_path"].format(chunk_index=row["data/chunk_index"], file_index=row["data/file_index"])


def kept_prefix(root: Path, info: dict, rows: dict[int, dict]) -> int:
    """How many leading episodes have both their metadata row and all their data rows on disk.

    Data files hold consecutive episodes; an episode's rows are in its file when the file's
    readable row count reaches the episode's end relative to the file's first episode.
    """
    file_rows: dict[Path, int | None] = {}
    file_start: dict[Path, int] = {}
    kept = 0
    while kept in rows:
        row = rows[kept]
        path = data_path(root, info, row)
        if path not in file_rows:
            file_rows[path] = readable_rows(path) if path.exists() else None
            file_start[path] = row["dataset_from_index"]
        available = file_rows[path]
        if available is None or row["dataset_to_index"] - file_start[path] > available:
            break
        kept += 1
    return kept


def write_atomically(path: Path, table: pa.Table) -> None:
    temporary = path.with_suffix(".repair.tmp")
    pq.write_table(table, temporary, compression="snappy")
    os.replace(temporary, path)


def trim_data_files(root: Path, info: dict, rows: dict[int, dict], kept: int, repair: Repair) -> None:
    """Remove data files that hold no kept frame; cut the last kept file after the last kept frame."""
    keep_rows: dict[Path, int] = {}
    for episode in range(kept):
        path = data_path(root, info, rows[episode])
        keep_rows[path] = keep_rows.get(path, 0) + rows[episode]["length"]
    for path in sorted((root / DATA_DIR).glob("*/*.parquet")):
        name = path.relative_to(root).as_posix()
        if path not in keep_rows:
            path.unlink()
            repair.removed_files.append(name)
        elif readable_rows(path) != keep_rows[path]:
            write_atomically(path, pq.read_table(path).slice(0, keep_rows[path]))
            repair.trimmed_files.append(name)


def trim_episode_files(root: Path, tables: dict[Path, pa.Table | None], kept: int, repair: Repair) -> None:
    """Remove episodes files with no kept episode; rewrite one that also lists dropped episodes."""
    for path, table in tables.items():
        name = path.relative_to(root).as_posix()
        if table is None:
            path.unlink()
            repair.removed_files.append(name)
            continue
        indices = np.asarray(table["episode_index"])
        if not (indices < kept).any():
            path.unlink()
            repair.removed_files.append(name)
        elif not (indices < kept).all():
            write_atomically(path, table.filter(pa.array(indices < kept)))
            repair.trimmed_files.append(name)


def episode_stats(row: dict) -> dict[str, dict[str, np.ndarray]]:
    """An episode's statistics from its ``stats/<feature>/<stat>`` columns, as LeRobot aggregates them."""
    stats: dict[str, dict[str, np.ndarray]] = {}
    for key, value in row.items():
        parts = key.split("/")
        if parts[0] == "stats" and len(parts) == 3 and value is not None:
            stats.setdefault(parts[1], {})[parts[2]] = np.asarray(value)
    return stats


def rewrite_info_and_stats(root: Path, info: dict, rows: dict[int, dict], kept: int) -> None:
    from lerobot.datasets.compute_stats import aggregate_stats
    from lerobot.datasets.io_utils import write_stats

    info["total_episodes"] = kept
    info["total_frames"] = int(sum(rows[e]["length"] for e in range(kept)))
    info["splits"] = {"train": f"0:{kept}"}
    temporary = root / INFO.with_suffix(".repair.tmp")
    temporary.write_text(json.dumps(info, indent=4))
    os.replace(temporary, root / INFO)
    if kept:
        stats = aggregate_stats([episode_stats(rows[e]) for e in range(kept)])
        write_stats({k: v for k, v in stats.items() if k in info["features"]}, root)


def repair_tail(root: Path) -> Repair:
    """Truncate the dataset at ``root`` to its last readable episode and fix its metadata to match.

    Does nothing (and says so in the returned ``Repair``) when every counted episode is readable.
    """
    try:
        info = json.loads((root / INFO).read_text())
    except (OSError, ValueError) as error:
        raise RuntimeError(
            f"{root / INFO} cannot be read ({error}); the dataset cannot be repaired. Record into a new --root."
        ) from error
    rows, tables = episode_rows(root)
    kept = kept_prefix(root, info, rows)
    counted = info["total_episodes"]
    repair = Repair(kept_episodes=kept, dropped_episodes=max(counted - kept, 0))
    data_files = sorted((root / DATA_DIR).glob("*/*.parquet"))
    intact = (
        kept == counted == len(rows)
        and all(t is not None for t in tables.values())
        and all(readable_rows(p) is not None for p in data_files)
    )
    if intact:
        return repair
    repair.dropped_frames = int(info["total_frames"] - sum(rows[e]["length"] for e in range(kept)))
    trim_data_files(root, info, rows, kept, repair)
    trim_episode_files(root, tables, kept, repair)
    rewrite_info_and_stats(root, info, rows, kept)
    return repair
