"""Unreadable parquet files and non-finite numbers, named before anything loads or trains on a dataset.

LeRobot reads a dataset's ``data/`` and ``meta/episodes/`` parquet files through the ``datasets``
library, which reports a damaged file (a recording killed before the file was closed, a copy cut
short, a full disk) as ``DatasetGenerationError``, the file itself named only in an earlier log
line; pyarrow, which the play samplers read with, says "Parquet magic bytes not found" and no
file at all. :func:`require_readable` reads each file's footer first (``pq.read_metadata``: the
last few KB of each file, no rows), so ``plato-segment`` and the samplers can say which file is
unreadable and how to fix it. A file damaged in its middle with its footer intact passes this
check; pyarrow then reports it when the rows are read. In LeRobot's own commands, which load the
dataset before our code runs, :func:`explain_unreadable_data_at_exit` adds the same line after
LeRobot's traceback.

A NaN or inf in a state or action column (a broken sensor, an edited file) trains into a NaN
checkpoint without a word: normalisation spreads it to the batch and the loss. :func:`non_finite_message`
names the first such frame (column, episode, frame) and the fix; ``plato-segment`` and every play
method's sampler refuse such data with it.
"""

from __future__ import annotations

import json
import sys
import traceback
from pathlib import Path
from types import TracebackType

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from plato_lerobot.features import SEGMENTATION_COLUMNS

CHECKED = ("data", "meta/episodes")  # the parquet folders LeRobot loads (chunk-*/file-*.parquet)


class UnreadableDataError(ValueError):
    """A parquet file of a dataset cannot be read; the message names it and the fix."""


class NonFiniteDataError(ValueError):
    """A numeric column of a dataset holds NaN or inf; the message names the frame and the fix."""


def non_finite_message(root: Path | str, columns: dict[str, np.ndarray], episode_index: np.ndarray) -> str | None:
    """One line naming the first non-finite frame of ``columns`` (rows = frames in episode order; ``episode_index``
    per row) and the fix, or None."""
    for key, values in columns.items():
        values = np.asarray(values)
        if not np.issubdtype(values.dtype, np.floating):
            continue
        bad = np.flatnonzero(~np.isfinite(values.reshape(len(values), -1)).all(axis=1))
        if len(bad):
            first = int(bad[0])
            episode = int(episode_index[first])
            frame = first - int(np.flatnonzero(episode_index == episode_index[first])[0])
            return (
                f"dataset {root}: column {key!r} holds NaN or inf in {len(bad)} frame(s), the first in episode "
                f"{episode} at frame {frame}; training on it would give a NaN model. Re-record "
                f"that play, or drop the episodes with lerobot-edit-dataset --repo_id <id> --root {root} "
                f'--operation.type delete_episodes --operation.episode_indices "[{episode}]" (then plato-segment again).'
            )
    return None


def unreadable_files(root: Path | str) -> list[tuple[Path, str]]:
    """Each parquet file of ``root``'s data and episodes folders whose footer cannot be read, and pyarrow's reason."""
    root = Path(root)
    bad = []
    for folder in CHECKED:
        for path in sorted((root / folder).glob("*/*.parquet")):
            try:
                pq.read_metadata(path)
            except (OSError, ValueError, pa.ArrowException) as error:
                bad.append((path, str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__))
    return bad


def _is_segmented(root: Path) -> bool:
    try:
        features = json.loads((root / "meta" / "info.json").read_text())["features"]
    except (OSError, ValueError, KeyError, TypeError):
        return False
    return any(key in features for key in SEGMENTATION_COLUMNS)


def fix_advice(root: Path) -> str:
    """How to get a readable dataset back: a raw recording is repaired by ``plato-record --resume``."""
    if _is_segmented(root):
        return (
            "this is a plato-segment output: rerun plato-segment --overwrite on its input (if that input is a "
            "recording a killed plato-record left unreadable, its plato-record command with --resume repairs it "
            "first), or restore the file from a copy or the Hub"
        )
    return (
        f"if it is a recording that a killed or full-disk plato-record left, rerun that plato-record command with "
        f"--resume (`plato-record --resume --root {root} ...`): it cuts the unreadable tail and says what it "
        "dropped; otherwise re-record the dataset or restore the file from a copy or the Hub"
    )


def unreadable_message(root: Path | str, bad: list[tuple[Path, str]]) -> str:
    """One line: the first unreadable file, how many others, and the fix."""
    root = Path(root)
    path, reason = bad[0]
    name = path.relative_to(root).as_posix() if path.is_relative_to(root) else str(path)
    more = ""
    if len(bad) > 1:
        others = ", ".join(str(other.relative_to(root).as_posix()) for other, _ in bad[1:4])
        more = f" (and {len(bad) - 1} more: {others}{', ...' if len(bad) > 4 else ''})"
    return (
        f"dataset {root}: {name} cannot be read ({reason}){more}; the file is cut short or damaged. "
        f"To fix it: {fix_advice(root)}."
    )


def readable_problem(root: Path | str) -> str | None:
    """The one-line message of :func:`unreadable_message`, or None when every file's footer reads."""
    bad = unreadable_files(root)
    return unreadable_message(root, bad) if bad else None


def require_readable(root: Path | str) -> None:
    """Raise :class:`UnreadableDataError`, naming the file and the fix, unless every parquet footer reads."""
    problem = readable_problem(root)
    if problem:
        raise UnreadableDataError(problem)


def _dataset_root_in(trace: TracebackType | None) -> Path | None:
    """The root of the innermost LeRobot dataset object whose method was running when the error rose."""
    root = None
    for frame, _ in traceback.walk_tb(trace):
        owner = frame.f_locals.get("self")
        if type(owner).__name__.startswith("LeRobotDataset") and getattr(owner, "root", None) is not None:
            root = Path(owner.root)
    return root


def explain_unreadable_data_at_exit() -> None:
    """In LeRobot's own commands, name the unreadable file and the fix after the traceback.

    ``lerobot-train`` loads the dataset before any of our code runs, so a damaged file ends in the
    ``datasets`` library's ``DatasetGenerationError``. This chains ``sys.excepthook``: LeRobot's
    traceback is printed as before, then, when the dataset being loaded has a file whose footer does
    not read, one line with :func:`unreadable_message`. Any other error passes through unchanged.
    """
    previous = sys.excepthook
    if getattr(previous, "names_unreadable_data", False):
        return

    def hook(kind, error, trace):
        previous(kind, error, trace)
        root = _dataset_root_in(trace)
        problem = readable_problem(root) if root is not None and root.is_dir() else None
        if problem:
            print(f"\n{Path(sys.argv[0]).name}: {problem}", file=sys.stderr)

    hook.names_unreadable_data = True
    sys.excepthook = hook
