"""Contact-based segmentation of raw play into PLATO interactions (``plato-segment``).

PLATO trains on *interactions*: a pre-interaction stretch where the robot approaches an
object, the contact itself, and the post-interaction stretch whose object states are the
goals. This module finds them exactly as the released code does (docs/reference.md, 'Segmentation'):

1. ``m_t = max(c_{t-3}, ..., c_{t+2})`` per episode (binary dilation, truncated at the
   episode ends): gaps of <= 5 non-contact steps are bridged, a raw run [a, b] becomes
   [a - 2, b + 3].
2. Every run of ``m`` gives a tuple ``(start_k, cs_k, ce_k, end_k)``: ``start_k`` is the
   previous run's ``ce`` (0 for the first), ``end_k`` the next run's ``cs`` (N for the last).
   Tuples are formed over *all* runs, and only then are runs longer than
   ``max_interaction_length`` (80 steps in 2D, 100 in 3D: each world's registry entry; ``plato-segment``
   takes the dataset's world's unless ``--max-interaction-length`` is given) dropped.

Without a ``contact`` column (play recorded by a robot with no contact sensor), ``--from-motion``
takes the raw bit from the robot's own state and the tracked object state instead: each world's
``tracked_contact`` (``worlds/tracking.py``, docs/segmentation.md). ``--object-noise-std`` first adds a
tracker's position noise to the recorded object state, to measure how either segmentation holds up.

The result is written as per-frame columns of a new LeRobotDataset (``features.py`` names
them): smoothed contact, the interaction a frame belongs to, its phase and the episode-relative
ranges a sampler needs, plus an ``observation.goal`` per frame so that any goal-conditioned
LeRobot policy can read a goal without a custom sampler.

The core is pure, vectorised numpy over the concatenated dataset: every function takes flat
arrays plus ``offsets`` (shape ``(E + 1,)``; episode ``e`` owns frames
``[offsets[e], offsets[e + 1])``), so tests feed it hand-made sequences. The LeRobot I/O, the
summary and the CLI are a thin layer at the bottom of the file.

Usage::

    plato-segment --input DIR --output DIR2 [--input-repo-id ID] [--output-repo-id ID2]
        [--max-interaction-length N] [--dilate-before 3 --dilate-after 2] [--seed 0]
        [--false-contact P] [--from-motion] [--object-noise-std S]
        [--plot-timeline EPISODE --plot-path timeline.png]
"""

from __future__ import annotations

import argparse
import json
import logging
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from huggingface_hub import constants as hub_constants
from lerobot.datasets import LeRobotDataset, add_features, aggregate_stats, remove_feature, write_stats
from lerobot.datasets.compute_stats import compute_episode_stats
from lerobot.utils.constants import HF_LEROBOT_HOME
from lerobot.utils.utils import flatten_dict
from tqdm import tqdm

from plato_lerobot.datasets.cards import write_card
from plato_lerobot.datasets.ffmpeg import note_missing_ffmpeg, quiet_missing_ffmpeg
from plato_lerobot.datasets.hub import HubUnreachableError, push_dataset, repo_id as hub_repo_id, require_hub_token
from plato_lerobot.datasets.integrity import non_finite_message, readable_problem
from plato_lerobot.datasets.lock import DatasetLockedError, ensure_not_being_written, writer_lock
from plato_lerobot.features import (
    ACTION,
    CONTACT,
    CONTACT_SMOOTHED,
    FPS,
    GOAL_END,
    INTERACTION_END,
    INTERACTION_INDEX,
    INTERACTION_START,
    OBS_ENV_STATE,
    OBS_GOAL,
    OBS_STATE,
    PHASE,
    PHASE_INTERACTION,
    PHASE_POST_INTERACTION,
    PHASE_PRE_INTERACTION,
    PHASE_UNASSIGNED,
    PRE_START,
    SEGMENTATION_COLUMNS,
    segmentation_features,
)
from plato_lerobot.lifetime import follow_parent_from_env
from plato_lerobot.worlds.lerobot_envs import object_noise_scale
from plato_lerobot.worlds.registry import DEFAULT_MAX_INTERACTION_LENGTH, WORLDS, load, max_interaction_length

logger = logging.getLogger(__name__)

MAX_INTERACTION_LENGTH_2D = WORLDS["block2d"].max_interaction_length  # 80
MAX_INTERACTION_LENGTH_3D = WORLDS["block3d_flat"].max_interaction_length  # 100
FALSE_CONTACT_MAX_LENGTH = 10  # raw steps (1 s): false contacts are short blips


# ======================================================================================
# Pure core: numpy arrays + episode offsets in, numpy arrays out.
# ======================================================================================


class SegmentationError(ValueError):
    """A dataset that cannot be segmented; the message says why and what to try."""


@dataclass(frozen=True)
class SegmentationParams:
    """The knobs of the segmentation. The defaults are the released code's Block2D values."""

    dilate_before: int = 3  # m_t looks back this many steps ...
    dilate_after: int = 2  # ... and ahead this many
    max_interaction_length: int = MAX_INTERACTION_LENGTH_2D  # smoothed steps; longer runs are dropped


@dataclass(frozen=True)
class Runs:
    """Runs of a boolean mask as interaction tuples, all indices *global* (dataset-wide frames).

    Run ``k`` lies in episode ``episode[k]``; its pre-interaction is ``[start, cs)``, the
    contact ``[cs, ce)`` and the post-interaction ``[ce, end)``.
    """

    episode: np.ndarray
    start: np.ndarray
    cs: np.ndarray
    ce: np.ndarray
    end: np.ndarray

    def __len__(self) -> int:
        return len(self.cs)

    @property
    def length(self) -> np.ndarray:
        return self.ce - self.cs

    def select(self, mask: np.ndarray) -> Runs:
        return Runs(self.episode[mask], self.start[mask], self.cs[mask], self.ce[mask], self.end[mask])


def episode_ids(offsets: np.ndarray) -> np.ndarray:
    """Episode index of every frame, from the ``(E + 1,)`` offsets."""
    return np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))


def offsets_from_episode_index(episode_index: np.ndarray) -> np.ndarray:
    """Offsets of a frame-ordered ``episode_index`` column; each episode must be contiguous."""
    if len(episode_index) == 0:
        return np.zeros(1, dtype=np.int64)
    change = np.flatnonzero(np.diff(episode_index)) + 1
    offsets = np.concatenate([[0], change, [len(episode_index)]]).astype(np.int64)
    if len(np.unique(episode_index[offsets[:-1]])) != len(offsets) - 1:
        raise SegmentationError("the frames of an episode are not contiguous; cannot segment")
    return offsets


def smooth_contact(contact: np.ndarray, offsets: np.ndarray, before: int = 3, after: int = 2) -> np.ndarray:
    """Binary dilation ``m_t = max(c_{t-before}, ..., c_{t+after})``, truncated at episode ends.

    Implemented as a windowed count on one cumulative sum, so the whole dataset is smoothed
    in a few array passes; the window is clipped to the frame's own episode.
    """
    contact = np.asarray(contact, dtype=bool).reshape(-1)
    t = np.arange(len(contact))
    episode = episode_ids(offsets)
    lo = np.maximum(t - before, offsets[:-1][episode])
    hi = np.minimum(t + after, offsets[1:][episode] - 1)
    csum = np.concatenate([[0], np.cumsum(contact, dtype=np.int64)])
    return csum[hi + 1] - csum[lo] > 0


def find_runs(mask: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(first, stop)`` global indices of the True runs of ``mask``; no run crosses an episode.

    ``stop`` is exclusive, so a run that reaches the end of its episode has ``stop = offsets[e+1]``.
    """
    mask = np.asarray(mask, dtype=bool).reshape(-1)
    n = len(mask)
    is_first = np.zeros(n, dtype=bool)
    is_first[offsets[:-1][offsets[:-1] < n]] = True
    is_last = np.zeros(n, dtype=bool)
    is_last[offsets[1:][offsets[1:] > 0] - 1] = True
    prev_off = np.concatenate([[False], ~mask[:-1]]) | is_first
    next_off = np.concatenate([~mask[1:], [False]]) | is_last
    return np.flatnonzero(mask & prev_off), np.flatnonzero(mask & next_off) + 1


def interaction_tuples(mask: np.ndarray, offsets: np.ndarray) -> Runs:
    """Every run of the smoothed contact as ``(start, cs, ce, end)`` (docs/reference.md, 'Segmentation', step 4).

    Tuples are built over all runs, before any filtering: a dropped run still bounds its
    neighbours' pre- and post-interaction.
    """
    cs, ce = find_runs(mask, offsets)
    episode = episode_ids(offsets)[cs] if len(cs) else np.zeros(0, dtype=np.int64)
    same_as_prev = np.concatenate([[False], episode[1:] == episode[:-1]])
    same_as_next = np.concatenate([episode[:-1] == episode[1:], [False]])
    start = np.where(same_as_prev, np.roll(ce, 1), offsets[:-1][episode])
    end = np.where(same_as_next, np.roll(cs, -1), offsets[1:][episode])
    return Runs(episode, start, cs, ce, end)


def keep_runs(runs: Runs, max_interaction_length: int) -> np.ndarray:
    """Segmentation step 5: keep runs of smoothed length <= the limit (no limit on the tuple)."""
    return runs.length <= max_interaction_length


def frame_columns(kept: Runs, offsets: np.ndarray) -> dict[str, np.ndarray]:
    """Per-frame segmentation columns (1-D int64, episode-relative ranges) from kept interactions.

    The kept tuples' ``[start, ce)`` ranges are disjoint, so each frame is owned by at most
    one interaction; ownership is painted with a difference array and one cumulative sum.
    Phase-0 frames carry the index of the interaction they lead to, so a sampler can list
    unique interactions from the phase 0 and 1 frames alike. Frames after the episode's last
    kept interaction are phase 2; frames owned by nobody before it lie around a dropped
    over-long run and are ``PHASE_UNASSIGNED``.
    """
    n = int(offsets[-1])
    k = np.arange(len(kept), dtype=np.int64)
    delta = np.zeros(n + 1, dtype=np.int64)
    delta[kept.start] += k + 1
    delta[kept.ce] -= k + 1
    owner = np.cumsum(delta[:n]) - 1
    owned = owner >= 0
    own = np.where(owned, owner, 0)  # safe gather index; masked below

    t = np.arange(n, dtype=np.int64)
    episode = episode_ids(offsets)
    ep_start = offsets[:-1][episode]

    last_ce = offsets[:-1].astype(np.int64)  # no kept interaction: the whole episode is phase 2
    if len(kept):
        is_last = np.concatenate([kept.episode[1:] != kept.episode[:-1], [True]])
        last_ce[kept.episode[is_last]] = kept.ce[is_last]

    phase = np.where(t >= last_ce[episode], PHASE_POST_INTERACTION, PHASE_UNASSIGNED)
    if len(kept):
        phase = np.where(owned, np.where(t < kept.cs[own], PHASE_PRE_INTERACTION, PHASE_INTERACTION), phase)

    def owned_range(values: np.ndarray) -> np.ndarray:
        if not len(kept):
            return np.full(n, -1, dtype=np.int64)
        return np.where(owned, values[own] - ep_start, -1)

    return {
        INTERACTION_INDEX: owner,
        PHASE: phase.astype(np.int64),
        INTERACTION_START: owned_range(kept.cs),
        INTERACTION_END: owned_range(kept.ce),
        PRE_START: owned_range(kept.start),
        GOAL_END: owned_range(kept.end),
    }


def sample_goal_indices(
    interaction_index: np.ndarray,
    kept: Runs,
    offsets: np.ndarray,
    rng: np.random.Generator,
    per_interaction: bool = False,
) -> np.ndarray:
    """Global frame index of each frame's goal object state.

    Frames of interaction ``k`` (phase 0 and 1) get an index uniform in its post-interaction
    ``[ce_k, end_k)`` (paper semantics: the goal is a state reached after the contact); when
    that range is empty (the episode ends in contact) the episode's last frame. All other
    frames get their episode's last frame. ``per_interaction`` draws one goal per interaction,
    shared by all its frames (consistent across an observation window); otherwise every frame
    draws its own (more goal diversity per interaction).
    """
    episode_last = offsets[1:][episode_ids(offsets)] - 1
    goal = episode_last.copy()
    owned = interaction_index >= 0
    if not len(kept) or not owned.any():
        return goal
    own = interaction_index[owned]
    u = rng.random(len(kept))[own] if per_interaction else rng.random(int(owned.sum()))
    span = (kept.end - kept.ce)[own]
    drawn = kept.ce[own] + np.floor(u * span).astype(np.int64)
    goal[owned] = np.where(span > 0, drawn, episode_last[owned])
    return goal


def inject_false_contacts(
    contact: np.ndarray,
    offsets: np.ndarray,
    percent: float,
    params: SegmentationParams,
    rng: np.random.Generator,
    max_length: int = FALSE_CONTACT_MAX_LENGTH,
) -> tuple[np.ndarray, int]:
    """Add raw false-positive contact runs so that ``percent`` % of kept interactions are false.

    For the paper's FC ablation. With K true kept interactions we add F = round(P K / (100 - P))
    runs. Each one must become its own kept interaction: it is placed inside a raw stretch whose
    smoothed contact is off, with enough clearance that its dilation neither touches a real
    run nor another false one. The free stretches are cut into slots of ``max_length`` steps
    plus that clearance, F slots are drawn without replacement, and each gets one run whose
    length is resampled from the dataset's own raw contact runs (clipped to ``max_length``).
    Returns the new raw contact and the number injected (fewer than F, with a warning, when
    the free space runs out).
    """
    if not 0 <= percent < 100:
        raise SegmentationError(f"--false-contact must be in [0, 100), got {percent}")
    contact = np.asarray(contact, dtype=bool).reshape(-1)
    before, after = params.dilate_before, params.dilate_after
    smoothed = smooth_contact(contact, offsets, before, after)
    runs = interaction_tuples(smoothed, offsets)
    n_true = int(keep_runs(runs, params.max_interaction_length).sum())
    n_wanted = round(percent * n_true / (100.0 - percent))
    if n_wanted == 0:
        return contact.copy(), 0

    longest = min(max_length, params.max_interaction_length - before - after)
    if longest < 1:
        raise SegmentationError("--max-interaction-length leaves no room for a false contact run")
    # A raw run [a, b] dilates to [a - after, b + before]; at least one smoothed-off frame
    # must separate it from its neighbours, real or false.
    clearance = before + after + 1
    slot = longest + clearance
    zero_first, zero_stop = find_runs(~smoothed, offsets)
    zero_episode = episode_ids(offsets)[zero_first]
    lo = np.where(zero_first > offsets[:-1][zero_episode], zero_first + after + 1, zero_first)
    hi = np.where(zero_stop < offsets[1:][zero_episode], zero_stop - before - 2, zero_stop - 1)
    n_slots = np.maximum(0, (hi - lo + 1 + clearance) // slot)
    total = int(n_slots.sum())
    n_injected = min(n_wanted, total)
    if n_injected < n_wanted:
        logger.warning("room for only %d of %d false contact runs", n_injected, n_wanted)
    if n_injected == 0:
        return contact.copy(), 0

    chosen = np.sort(rng.choice(total, size=n_injected, replace=False))
    stretch = np.searchsorted(np.cumsum(n_slots), chosen, side="right")
    slot_in_stretch = chosen - (np.cumsum(n_slots) - n_slots)[stretch]
    raw_first, raw_stop = find_runs(contact, offsets)
    lengths = np.clip(rng.choice(raw_stop - raw_first, size=n_injected), 1, longest)
    first = lo[stretch] + slot_in_stretch * slot + rng.integers(0, longest - lengths + 1)

    delta = np.zeros(len(contact) + 1, dtype=np.int64)
    delta[first] += 1
    delta[first + lengths] -= 1
    return contact | (np.cumsum(delta[:-1]) > 0), n_injected


def add_tracker_noise(
    env_state: np.ndarray, world: str, position_std: float, angle_std: float, rng: np.random.Generator
) -> np.ndarray:
    """The object state as a noisy tracker would have recorded it: Gaussian noise on its position (and
    orientation) entries, the same per-entry stds as ``--env.object_noise_std`` in evaluation."""
    scale = object_noise_scale(world, position_std, angle_std)
    return (env_state + scale * rng.standard_normal(env_state.shape)).astype(env_state.dtype)


@dataclass
class Segmentation:
    """Everything the transform computes; ``columns`` holds the per-frame output columns."""

    contact: np.ndarray  # raw bit actually segmented (false contacts included)
    runs: Runs  # every smoothed run
    kept_mask: np.ndarray  # which of ``runs`` are interactions
    columns: dict[str, np.ndarray]  # CONTACT_SMOOTHED and the int64 columns, 1-D
    goal_index: np.ndarray  # global frame index of each frame's goal state

    @property
    def interactions(self) -> Runs:
        return self.runs.select(self.kept_mask)


def segment(
    contact: np.ndarray,
    offsets: np.ndarray,
    params: SegmentationParams,
    rng: np.random.Generator,
    goal_per_interaction: bool = False,
) -> Segmentation:
    """Smooth, find and filter interactions, paint the per-frame columns and draw goals."""
    smoothed = smooth_contact(contact, offsets, params.dilate_before, params.dilate_after)
    runs = interaction_tuples(smoothed, offsets)
    kept_mask = keep_runs(runs, params.max_interaction_length)
    kept = runs.select(kept_mask)
    columns = {CONTACT_SMOOTHED: smoothed, **frame_columns(kept, offsets)}
    goal_index = sample_goal_indices(columns[INTERACTION_INDEX], kept, offsets, rng, goal_per_interaction)
    return Segmentation(np.asarray(contact, dtype=bool).reshape(-1), runs, kept_mask, columns, goal_index)


def check_interactions(
    result: Segmentation, offsets: np.ndarray, params: SegmentationParams, source: str = "contact"
) -> None:
    """Raise ``SegmentationError`` with the statistics that explain an empty segmentation."""
    if result.kept_mask.any():
        return
    n_frames, n_episodes = int(offsets[-1]), len(offsets) - 1
    n_runs = len(result.runs)
    n_long = int((~result.kept_mask).sum())
    raw_fraction = float(result.contact.mean()) if n_frames else 0.0
    raise SegmentationError(
        f"no interaction found in {n_frames} frames, {n_episodes} episodes: "
        f"raw {source} fraction {raw_fraction:.4f}, runs found: {n_runs}, "
        f"dropped as too long: {n_long} (limit {params.max_interaction_length} smoothed steps, "
        f"longest run {int(result.runs.length.max()) if n_runs else 0}). "
        "Check the contact signal (with --from-motion: the world's TRACKING thresholds, docs/segmentation.md), "
        "or raise --max-interaction-length."
    )


# ======================================================================================
# LeRobot I/O: read the raw columns, write a new dataset with the segmentation added.
# ======================================================================================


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


def arrow_column(dataset: LeRobotDataset, key: str) -> np.ndarray:
    """One column of the loaded dataset as numpy, straight from the memory-mapped Arrow table.

    LeRobot stores shape-(1,) features as scalars and vectors as fixed-size lists; flattening
    the Arrow list avoids materialising one Python object per frame.
    """
    column = dataset.hf_dataset.data.column(key).combine_chunks()
    if pa.types.is_fixed_size_list(column.type):
        return column.flatten().to_numpy(zero_copy_only=False).reshape(len(column), column.type.list_size)
    return column.to_numpy(zero_copy_only=False)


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
    offsets = offsets_from_episode_index(episode)
    return RawPlay(
        offsets=offsets,
        episode_index=episode[offsets[:-1]],
        agent_state=arrow_column(dataset, OBS_STATE).astype(np.float32, copy=False) if OBS_STATE in features else None,
        action=arrow_column(dataset, ACTION).astype(np.float32, copy=False) if ACTION in features else None,
        env_state=arrow_column(dataset, OBS_ENV_STATE).astype(np.float32, copy=False),
        env_state_names=features[OBS_ENV_STATE].get("names"),
        contact=arrow_column(dataset, CONTACT).astype(bool).reshape(-1) if CONTACT in features else None,
        fps=float(dataset.meta.fps),
    )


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


# ======================================================================================
# Summary, timeline plot and CLI.
# ======================================================================================


def text_histogram(values: np.ndarray, edges: np.ndarray, width: int = 40) -> list[str]:
    """One line per bin ``[lo, hi)``: range, bar, count."""
    counts, _ = np.histogram(values, bins=edges)
    scale = width / max(1, counts.max(initial=0))
    return [
        f"  {int(lo):>4d}-{int(hi) - 1:<4d} {'#' * int(np.ceil(c * scale)):<{width}s} {c}"
        for lo, hi, c in zip(edges[:-1], edges[1:], counts, strict=True)
    ]


def summary(result: Segmentation, offsets: np.ndarray, params: SegmentationParams, n_false: int) -> str:
    """Human-readable account of what the segmentation found."""
    kept = result.interactions
    n_frames, n_episodes = int(offsets[-1]), len(offsets) - 1
    per_episode = np.bincount(kept.episode, minlength=n_episodes)
    phase = result.columns[PHASE]
    fractions = {
        name: float(np.mean(phase == value))
        for name, value in (
            ("pre", PHASE_PRE_INTERACTION),
            ("interaction", PHASE_INTERACTION),
            ("post", PHASE_POST_INTERACTION),
            ("unassigned", PHASE_UNASSIGNED),
        )
    }
    limit = params.max_interaction_length
    edges = np.unique(np.concatenate([np.arange(1, limit + 1, 10), [limit + 1]]))
    n_dropped = int((~result.kept_mask).sum())
    lines = [
        f"{n_frames} frames in {n_episodes} episodes, raw contact {result.contact.mean():.1%} of frames",
        (
            f"{len(result.runs)} smoothed runs, {n_dropped} dropped as longer than {limit} steps -> "
            f"{len(kept)} interactions ({n_false} of them injected false contacts)"
        ),
        (
            f"interactions per episode: mean {per_episode.mean():.2f}, min {per_episode.min()}, "
            f"max {per_episode.max()}; episodes without any: {int((per_episode == 0).sum())}"
        ),
        (
            f"frames in interaction (phase 1): {fractions['interaction']:.1%}; pre-interaction "
            f"{fractions['pre']:.1%}, after the last interaction {fractions['post']:.1%}, "
            f"unassigned (around dropped runs) {fractions['unassigned']:.1%}"
        ),
        "interaction length histogram (smoothed steps):",
        *text_histogram(kept.length, edges),
    ]
    return "\n".join(lines)


def plot_timeline(
    result: Segmentation, recorded_contact: np.ndarray | None, offsets: np.ndarray, episode: int, path: Path
) -> None:
    """PNG of one episode: raw contact, smoothed contact, phase and interaction ids over time.

    Uses a bare ``Figure`` (no pyplot) so it works without a display and leaves the global
    matplotlib state alone.
    """
    from matplotlib.figure import Figure

    lo, hi = offsets[episode], offsets[episode + 1]
    t = np.arange(hi - lo)
    fig = Figure(figsize=(12, 6), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    raw = result.contact[lo:hi]
    axes[0].step(t, raw, where="post", color="tab:red", label="segmented")
    if recorded_contact is not None and not np.array_equal(recorded_contact[lo:hi], raw):
        axes[0].step(t, recorded_contact[lo:hi], where="post", color="black", label="recorded")
        axes[0].legend(loc="upper right")
    axes[0].set_ylabel("raw contact")
    axes[1].step(t, result.columns[CONTACT_SMOOTHED][lo:hi], where="post", color="tab:orange")
    axes[1].set_ylabel("smoothed")
    axes[2].step(t, result.columns[PHASE][lo:hi], where="post", color="tab:blue")
    axes[2].set_yticks([-1, 0, 1, 2], ["unassigned", "pre", "interaction", "post"])
    axes[2].set_ylabel("phase")
    index = result.columns[INTERACTION_INDEX][lo:hi]
    axes[3].step(t, index, where="post", color="tab:green")
    for k in np.unique(index[index >= 0]):
        span = t[index == k]
        axes[3].axvspan(span[0], span[-1] + 1, alpha=0.15, color=f"C{k % 10}")
        axes[3].text((span[0] + span[-1] + 1) / 2, k, str(k), ha="center", va="bottom", fontsize=8)
    axes[3].set_ylabel("interaction")
    axes[3].set_xlabel("frame index")
    for ax in axes[:2]:
        ax.set_yticks([0, 1])
    fig.suptitle(f"episode {episode}: {len(np.unique(index[index >= 0]))} interactions")
    fig.savefig(path, dpi=100)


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


def input_problem(input_dir: Path | None, repo_id: str) -> str | None:
    """Why the input cannot be read, checked on disk before LeRobot is asked, or None.

    LeRobot treats a folder it cannot read as a Hub dataset to download, so a mistyped path
    otherwise ends in an ``OfflineModeIsEnabled`` / "repository not found" error that never
    names the folder. A Hub id (no ``--input``) is checked only where it must be read locally:
    a cached copy, or offline.
    """
    if input_dir is not None:
        return dataset_problem(input_dir, repo_id, "--input")
    cached = HF_LEROBOT_HOME / repo_id
    if cached.exists():
        return dataset_problem(cached, repo_id, f"--input-repo-id {repo_id} (cached at {cached})")
    if hub_constants.HF_HUB_OFFLINE:
        return (
            f"--input-repo-id {repo_id}: no local copy at {cached} and the Hub is offline (HF_HUB_OFFLINE=1); "
            "pass --input DIR for a dataset on disk, or unset HF_HUB_OFFLINE to download it"
        )
    return None


def dataset_problem(root: Path, repo_id: str, label: str) -> str | None:
    """What is missing for ``root`` to be a segmentable LeRobotDataset, or None.

    Besides ``meta/info.json`` (a dataset at all) and at least one episode, the input needs
    ``meta/stats.json``: the output copies those statistics and only adds the new columns', so
    without them it would silently lack the normalisation stats every policy trains with. Last,
    every parquet footer must read (``integrity.readable_problem``: the unreadable file and the fix).
    """
    if not root.exists():
        return f"{label} {root} does not exist; give the folder plato-record wrote (the one holding meta/info.json)"
    if not root.is_dir():
        return f"{label} {root} is a file; give the dataset folder (the one holding meta/info.json)"
    info = root / "meta" / "info.json"
    if not info.is_file():
        inner = sorted(str(path.parent.parent) for path in root.glob("*/meta/info.json"))
        hint = (
            f"; did you mean {inner[0]}?"
            if inner
            else "; record one with plato-record, or point at the folder holding meta/"
        )
        return f"{label} {root} is not a LeRobotDataset: it has no meta/info.json{hint}"
    try:
        episodes = json.loads(info.read_text())["total_episodes"]
    except (ValueError, KeyError, TypeError) as error:
        return f"{label} {root}: meta/info.json is not a LeRobot dataset description ({error!r})"
    if episodes == 0:
        return f"{label} {root} holds no episodes (meta/info.json says total_episodes 0): nothing to segment"
    if not (root / "meta" / "stats.json").is_file():
        return missing_stats_message(root, repo_id, label)
    unreadable = readable_problem(root)  # LeRobot would say DatasetGenerationError, naming no file
    if unreadable:
        return f"{label} {unreadable}"
    return None


def missing_stats_message(root: Path, repo_id: str, label: str) -> str:
    """The refusal for a dataset without statistics, naming LeRobot's own way to compute them."""
    return (
        f"{label} {root} has no meta/stats.json (the statistics the output copies and policies normalise with). "
        f"Compute them with LeRobot: lerobot-edit-dataset --repo_id {repo_id} --root {root} --new_root {root} "
        "--operation.type recompute_stats --operation.overwrite true "
        "(or lerobot.datasets.recompute_stats in Python), then rerun plato-segment"
    )


def separation_problem(input_root: Path, output: Path) -> str | None:
    """Why ``output`` may not be written next to ``input_root``, or None.

    Writing the output replaces it as a whole (``--overwrite``) and LeRobot copies the input
    file by file into it, so an output equal to, inside or around the input would delete or
    recurse into the data being read. Symlinks are resolved, so no alias slips through.
    """
    source, target = input_root.resolve(), output.resolve()
    if source == target:
        return f"--output {target} is the input dataset: the input is never modified; choose another --output"
    if target.is_relative_to(source):
        return f"--output {target} lies inside the input dataset {source}; choose an --output outside it"
    if source.is_relative_to(target):
        return (
            f"the input dataset {source} lies inside --output {target}, which plato-segment would replace; "
            "choose an --output that does not contain the input"
        )
    return None


def output_problem(output: Path, overwrite: bool) -> str | None:
    """Why ``output`` cannot be written (with or without ``--overwrite``), or None.

    ``--overwrite`` deletes the folder, so it is only honoured for what plato-segment could
    have written itself: a LeRobotDataset (``meta/info.json``) or an empty folder. Anything
    else is named, so a mistyped ``--output`` never costs unrelated files.
    """
    if not output.exists():
        return None
    if not output.is_dir():
        return f"--output {output} is a file, not a dataset folder; choose another --output"
    is_dataset = (output / "meta" / "info.json").is_file()
    entries = sorted(entry.name for entry in output.iterdir())
    if is_dataset or not entries:
        if overwrite:
            return None
        kind = "a LeRobotDataset" if is_dataset else "an empty folder"
        return f"{output} exists ({kind}); pass --overwrite to replace it"
    shown = ", ".join(entries[:5]) + (f", ... ({len(entries)} entries)" if len(entries) > 5 else "")
    return (
        f"--output {output} exists and is not a LeRobotDataset (no meta/info.json); it holds: {shown}. "
        "plato-segment only replaces a dataset or an empty folder, even with --overwrite: "
        "choose another --output, or move those files away yourself"
    )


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
    print(summary(result, raw.offsets, params, n_false))
    print(
        f"throughput: transform {n_frames / transform_s:,.0f} frames/s ({transform_s:.3f} s), "
        f"end to end {n_frames / total_s:,.0f} frames/s ({total_s:.1f} s)"
    )
    if plot_episode is not None:
        path = args.plot_path or Path(f"timeline_episode_{args.plot_timeline}.png")
        plot_timeline(result, raw.contact, raw.offsets, plot_episode, path)
        print(f"timeline of episode {args.plot_timeline} written to {path}")
    world = dataset.meta.robot_type or "unknown"
    stats_text = summary(result, raw.offsets, params, n_false)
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
