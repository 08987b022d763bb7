"""Which play episodes a recording holds: episode id ``i`` played seed ``seed + i``.

``--resume`` records exactly the missing ids, so the ids must stay right when a dataset is changed
by LeRobot's own tools. They are kept twice:

- ``plato_episode_id`` and ``plato_seed``, columns of ``meta/episodes`` (one row per episode,
  written through LeRobot's ``save_episode`` metadata). LeRobot 0.6.1's merge
  (``aggregate_datasets``, ``lerobot-edit-dataset --operation.type merge``) copies every column of
  those files, so merged datasets keep them; its delete and split rebuild the rows from a fixed set
  of keys and drop them.
- ``meta/plato_episode_ids.json`` (``{"seed": s, "episode_ids": [...]}``; older recordings: a bare
  list), which LeRobot ignores, never copies, and which is the only record of ``--video``
  recordings (LeRobot's own ``save_episode`` takes no extra metadata).

``recorded`` reads them and refuses, naming the reason, whenever they cannot be trusted: a
dataset whose ids do not cover its ``total_episodes`` (edited after recording) or that has none
at all (LeRobot's delete/split) would otherwise be resumed with seeds it already holds.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from plato_lerobot.features import EPISODE_ID_COLUMN, RECORDING_SEED_COLUMN

IDS_FILE = Path("meta") / "plato_episode_ids.json"
FIX = (
    "Record the missing episodes into a new --root (same --seed) and merge the two with "
    "`lerobot-edit-dataset --operation.type merge`."
)


class EpisodeIdsError(ValueError):
    """The dataset's episode ids are missing or disagree with its episodes; resuming would duplicate seeds."""


@dataclass
class EpisodeIds:
    ids: list[int]  # in the dataset's episode order
    seeds: set[int] = field(default_factory=set)  # the --seed of the recording(s); empty when unknown


def total_episodes(root: Path) -> int | None:
    info = root / "meta" / "info.json"
    return json.loads(info.read_text())["total_episodes"] if info.exists() else None


def read_ids_file(root: Path) -> tuple[list[int], int | None] | None:
    """(ids, seed) from the ids file as written (seed None in the old bare-list format); None without one."""
    path = root / IDS_FILE
    if not path.exists():
        return None
    content = json.loads(path.read_text())
    if isinstance(content, list):
        return content, None
    return content["episode_ids"], content["seed"]


def write_ids_file(root: Path, ids: list[int], seed: int | None) -> None:
    """Replace the ids file in one step: a kill while writing leaves the old list, never half a list."""
    temporary = root / IDS_FILE.with_suffix(".tmp")
    temporary.write_text(json.dumps({"seed": seed, "episode_ids": ids}))
    os.replace(temporary, root / IDS_FILE)


def read_id_columns(root: Path) -> tuple[list[int | None], list[int | None]] | None:
    """(ids, seeds) per episode in episode order from ``meta/episodes``; None when no file has the columns.

    An episode in a file without them (merged from another source) reads as None.
    """
    import pyarrow.parquet as pq

    rows: list[tuple[int, int | None, int | None]] = []
    found = False
    for path in sorted((root / "meta" / "episodes").glob("*/*.parquet")):
        names = pq.read_schema(path).names
        has = EPISODE_ID_COLUMN in names and RECORDING_SEED_COLUMN in names
        found |= has
        table = pq.read_table(
            path, columns=["episode_index", *([EPISODE_ID_COLUMN, RECORDING_SEED_COLUMN] if has else [])]
        )
        for row in table.to_pylist():
            rows.append((row["episode_index"], row.get(EPISODE_ID_COLUMN), row.get(RECORDING_SEED_COLUMN)))
    if not found:
        return None
    rows.sort()
    return [r[1] for r in rows], [r[2] for r in rows]


def carries_id_columns(root: Path) -> bool:
    """Whether new episodes of the dataset at ``root`` get the id columns: yes unless it already has
    episodes without them (an older recording; mixed schemas would not load)."""
    if not total_episodes(root):
        return True
    return read_id_columns(root) is not None


def recorded(root: Path) -> EpisodeIds:
    """The ids (and recording seeds) of the dataset at ``root``; raises ``EpisodeIdsError`` when they
    cannot be trusted. No dataset, or one without episodes: no ids."""
    total = total_episodes(root)
    saved = read_ids_file(root)
    if not total:
        return EpisodeIds([], {saved[1]} if saved and saved[1] is not None else set())
    columns = read_id_columns(root)
    if columns is not None:
        ids, seeds = columns
        missing = sum(i is None for i in ids)
        if missing or len(ids) != total:
            raise EpisodeIdsError(
                f"{root}: {missing or abs(total - len(ids))} of its {total} episodes carry no {EPISODE_ID_COLUMN} in "
                "meta/episodes (merged with episodes plato-record did not write?), so --resume cannot tell which "
                f"play seeds it holds. {FIX}"
            )
        return EpisodeIds(ids, set(seeds))
    if saved is not None:
        ids, seed = saved
        if len(ids) != total:
            raise EpisodeIdsError(
                f"{root / IDS_FILE} lists {len(ids)} episode ids but meta/info.json counts {total} episodes: the "
                "dataset was changed after recording (e.g. by lerobot-edit-dataset), so --resume cannot tell which "
                f"play seeds it holds. {FIX}"
            )
        return EpisodeIds(ids, set() if seed is None else {seed})
    raise EpisodeIdsError(
        f"{root} holds {total} episodes but no plato episode ids (neither the {EPISODE_ID_COLUMN} column of "
        f"meta/episodes nor {IDS_FILE}); LeRobot's delete and split drop both. Resuming would record play seeds "
        f"it may already hold. {FIX}"
    )
