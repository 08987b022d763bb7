"""Segmentation's LeRobot I/O: raw play read as flat arrays with episode offsets, the segmented dataset written with fresh stats."""

from __future__ import annotations

import logging
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from lerobot.datasets import LeRobotDataset, add_features, aggregate_stats, remove_feature, write_stats
from lerobot.datasets.compute_stats import compute_episode_stats
from lerobot.utils.utils import flatten_dict
from tqdm import tqdm

from plato_lerobot.datasets.frames import column_array, episode_offsets
from plato_lerobot.datasets.integrity import non_finite_message
from plato_lerobot.datasets.segment import Segmentation, SegmentationError
from plato_lerobot.features import (
    ACTION,
    CONTACT,
    FPS,
    OBS_ENV_STATE,
    OBS_GOAL,
    OBS_STATE,
    SEGMENTATION_COLUMNS,
    segmentation_features,
)
from plato_lerobot.worlds.registry import WORLDS, load

logger = logging.getLogger(__name__)


@dataclass
class RawPlay:
    """The columns of a raw play dataset the transform needs, as flat numpy arrays."""

    offsets: np.ndarray
    episode_index: np.ndarray  # episode_index value of each episode in ``offsets`` order
    agent_state: np.ndarray | None  # the robot's state and ...
    action: np.ndarray | None  # ... its commands (--from-motion reads both)
    env_state: np.ndarray
    env_state_names: list[str] | None
    contact: np.ndarray | None  # the recorded sensor; None when the dataset has no contact column
    fps: float
    task: np.ndarray | None = None  # each frame's LeRobot task (the scripted primitive's name), for the summary


def arrow_column(dataset: LeRobotDataset, key: str) -> np.ndarray:
    """One column of the loaded dataset as numpy, straight from the memory-mapped Arrow table.

    LeRobot stores shape-(1,) features as scalars and vectors as fixed-size lists; flattening
    the Arrow list avoids materialising one Python object per frame.
    """
    return column_array(dataset.hf_dataset.data.column(key))


def read_raw_play(dataset: LeRobotDataset, from_motion: bool) -> RawPlay:
    """Episode offsets, robot and object states and the raw contact bit (required unless ``from_motion``)."""
    features = dataset.meta.features
    if OBS_ENV_STATE not in features:
        raise SegmentationError(f"dataset has no '{OBS_ENV_STATE}' column: goals cannot be drawn")
    if not from_motion and CONTACT not in features:
        raise SegmentationError(
            f"dataset has no '{CONTACT}' column; pass --from-motion to segment from the robot's state and the "
            "tracked object state instead"
        )
    if from_motion and (dataset.meta.robot_type not in WORLDS or OBS_STATE not in features or ACTION not in features):
        raise SegmentationError(
            f"--from-motion reads the world's geometry, but this dataset's robot_type {dataset.meta.robot_type!r} "
            f"(meta/info.json) is none of {sorted(WORLDS)}, or it lacks '{OBS_STATE}' or '{ACTION}': "
            "record it with plato-record"
        )
    index = arrow_column(dataset, "index")
    if np.any(np.diff(index) <= 0):
        raise SegmentationError("frames are not stored in increasing 'index' order")
    episode = arrow_column(dataset, "episode_index")
    try:
        offsets = episode_offsets(episode)
    except ValueError as error:
        raise SegmentationError(f"{error}; cannot segment") from None
    return RawPlay(
        offsets=offsets,
        episode_index=episode[offsets[:-1]],
        agent_state=arrow_column(dataset, OBS_STATE).astype(np.float32, copy=False) if OBS_STATE in features else None,
        action=arrow_column(dataset, ACTION).astype(np.float32, copy=False) if ACTION in features else None,
        env_state=arrow_column(dataset, OBS_ENV_STATE).astype(np.float32, copy=False),
        env_state_names=features[OBS_ENV_STATE].get("names"),
        contact=arrow_column(dataset, CONTACT).astype(bool).reshape(-1) if CONTACT in features else None,
        fps=float(dataset.meta.fps),
        task=frame_tasks(dataset),
    )


def frame_tasks(dataset: LeRobotDataset) -> np.ndarray | None:
    """Each frame's task string (object array), or None for a dataset without LeRobot's task table."""
    if "task_index" not in dataset.meta.features or dataset.meta.tasks is None:
        return None
    names = np.empty(int(dataset.meta.tasks["task_index"].max()) + 1, dtype=object)
    names[dataset.meta.tasks["task_index"].to_numpy()] = dataset.meta.tasks.index.to_numpy()
    return names[arrow_column(dataset, "task_index").astype(np.int64)]


def tracked_contact(raw: RawPlay, world: str) -> np.ndarray:
    """The raw contact bit from the robot's and the tracked object's states: the world's ``tracked_contact``."""
    env_class = load(WORLDS[world].entry_point)
    return env_class.tracked_contact(raw.agent_state, raw.env_state, raw.action, raw.offsets, raw.fps)


def require_finite(dataset: LeRobotDataset, raw: RawPlay) -> None:
    """Refuse NaN or inf in any numeric column, naming the first frame: the output would copy it, and
    its statistics, into every policy's normalisation and loss."""
    numeric = [
        key
        for key, feature in dataset.meta.features.items()
        if feature["dtype"].startswith(("float", "int", "uint")) and key != "index"
    ]
    columns = {key: arrow_column(dataset, key) for key in numeric}
    episode = np.repeat(raw.episode_index, np.diff(raw.offsets))
    if problem := non_finite_message(dataset.root, columns, episode):
        raise SegmentationError(problem)


def require_world_rate(dataset: LeRobotDataset) -> None:
    """A recording of one of our worlds is 10 Hz play; another fps in ``meta/info.json`` (an edited file) would
    be carried into the segmented play and make motion speeds and evaluation timing wrong without a word."""
    world = dataset.meta.robot_type
    if world in WORLDS and int(round(dataset.meta.fps)) != FPS:
        raise SegmentationError(
            f"{dataset.root}/meta/info.json says fps {dataset.meta.fps}, but {world} play is recorded at {FPS} Hz "
            f'(every world steps at {FPS} Hz): set "fps": {FPS} there if the file was edited, or re-record it.'
        )


def output_features(
    result: Segmentation, raw: RawPlay, noisy_state: bool = False
) -> dict[str, tuple[np.ndarray, dict]]:
    """The new columns in ``dataset_tools.modify_features``'s ``{key: (values, info)}`` form."""
    info = segmentation_features()
    goal_info = {"dtype": "float32", "shape": (raw.env_state.shape[1],), "names": raw.env_state_names}
    columns = {key: (result.columns[key], info[key]) for key in SEGMENTATION_COLUMNS}
    columns[OBS_GOAL] = (raw.env_state[result.goal_index], goal_info)
    if noisy_state:  # the tracker's view replaces the recorded object state
        columns[OBS_ENV_STATE] = (raw.env_state, goal_info)
    return columns


def episode_stats(columns: dict[str, tuple[np.ndarray, dict]], offsets: np.ndarray) -> list[dict]:
    """Per-episode statistics of ``columns`` with LeRobot's own ``compute_episode_stats``.

    The recorder computes stats the same way (per episode, then ``aggregate_stats``), so an
    unedited recording's columns get back exactly its numbers, and every column those
    ``recompute_stats`` would give it.
    """
    features = {key: info for key, (_, info) in columns.items()}
    stats = []
    for e in tqdm(range(len(offsets) - 1), desc="Statistics", unit="episode", leave=False):
        lo, hi = offsets[e], offsets[e + 1]
        stats.append(compute_episode_stats({key: values[lo:hi] for key, (values, _) in columns.items()}, features))
    return stats


def write_episode_stats(root: Path, per_episode: list[dict], episode_index: np.ndarray) -> None:
    """Write every column's per-episode stats into ``meta/episodes`` (``stats/<key>/<stat>``).

    ``modify_features`` copies the episode metadata unchanged, and LeRobot's
    ``delete_episodes`` / ``split_dataset`` rebuild ``stats.json`` from these per-episode
    entries: without them a split of the segmented dataset would silently lose the stats of
    the new columns.
    """
    position = {int(e): i for i, e in enumerate(episode_index)}
    for path in sorted((root / "meta" / "episodes").glob("*/*.parquet")):
        table = pq.read_table(path)
        rows = [per_episode[position[int(e)]] for e in table.column("episode_index").to_numpy()]
        for name in flatten_dict({"stats": rows[0]}):
            _, key, stat = name.split("/")
            item = pa.int64() if stat == "count" else pa.float64()
            values = [np.asarray(row[key][stat]).reshape(-1).tolist() for row in rows]
            if name in table.column_names:
                table = table.drop_columns(name)
            table = table.append_column(name, pa.array(values, type=pa.list_(item)))
        pq.write_table(table, path)


def numeric_columns(dataset: LeRobotDataset) -> dict[str, tuple[np.ndarray, dict]]:
    """Every numeric column of ``dataset`` (images and videos excepted), in ``output_features``' form."""
    return {
        key: (arrow_column(dataset, key), info)
        for key, info in dataset.meta.features.items()
        if info["dtype"] not in ("image", "video", "string", "language")
    }


def write_segmented(
    dataset: LeRobotDataset,
    columns: dict[str, tuple[np.ndarray, dict]],
    raw: RawPlay,
    output: Path,
    repo_id: str,
) -> LeRobotDataset:
    """A new dataset = the input + ``columns``, with stats for every column.

    The copy (data, videos, episode metadata) is LeRobot's ``modify_features``; columns of
    an earlier segmentation are replaced. It copies the input's stats and leaves the new
    columns without any, so the stats of every numeric column, the input's included, are
    computed here from the data as written (``fresh_stats``) and stored through ``write_stats``
    and the episode metadata. Image and video stats (sampled frames) are the input's.
    """
    every_column = {**numeric_columns(dataset), **columns}
    input_stats = dict(dataset.meta.stats or {})  # not the stripped copy's below: LeRobot recomputes some of those
    replaced = [key for key in columns if key in dataset.meta.features]
    if replaced:
        # modify_features refuses to add a key the source has, even one it is told to remove.
        logger.info("replacing the columns of an earlier segmentation: %s", replaced)
        stripped = output.with_name(output.name + ".unsegmented")
        dataset = remove_feature(dataset, replaced, output_dir=stripped, repo_id=repo_id)
    try:
        new = add_features(dataset, columns, output_dir=output, repo_id=repo_id)
    finally:
        if replaced:
            shutil.rmtree(stripped, ignore_errors=True)
    per_episode = episode_stats(every_column, raw.offsets)
    stats, rewritten = fresh_stats(
        {**dict(new.meta.stats or {}), **input_stats}, aggregate_stats(per_episode), set(columns)
    )
    write_stats(stats, new.root)
    new.meta.stats = stats
    write_episode_stats(new.root, [{key: row[key] for key in rewritten} for row in per_episode], raw.episode_index)
    return new


def fresh_stats(copied: dict, computed: dict, new_columns: set[str]) -> tuple[dict, list[str]]:
    """The output's stats: the computed ones wherever the copied input's do not match its data.

    The recorder's numbers and these agree to float rounding on an untouched recording, and the
    input's are kept there, so a segmentation changes no normalisation (training stays bit for
    bit reproducible). An input edited after recording (a value fixed in a data file) carries
    stale stats, which every policy would normalise with: those columns are replaced and named.
    Returns the stats and the columns whose stats were (re)written.
    """
    stale = [
        key
        for key in computed
        if key not in new_columns and key in copied and not stats_match(copied[key], computed[key])
    ]
    if stale:
        logger.warning(
            "the input's statistics of %s do not match its data (edited after recording?): recomputed", ", ".join(stale)
        )
    rewritten = sorted(new_columns | set(stale) | (set(computed) - set(copied)))
    return {**copied, **{key: computed[key] for key in rewritten}}, rewritten


def stats_match(copied: dict, computed: dict) -> bool:
    return all(
        stat in copied
        and np.allclose(np.asarray(copied[stat], np.float64), np.asarray(value, np.float64), rtol=1e-5, atol=1e-6)
        for stat, value in computed.items()
    )
