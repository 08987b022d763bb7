"""Contact-based segmentation of raw play into PLATO interactions: the pure transform behind ``plato-segment``.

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
``[offsets[e], offsets[e + 1])``), so tests feed it hand-made sequences. The LeRobot I/O is ``segment_io.py``, the pre-flight
checks ``segment_checks.py``, the summary and plot ``segment_report.py``, and the command
``scripts/plato_segment.py``."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from plato_lerobot.features import (
    CONTACT_SMOOTHED,
    GOAL_END,
    INTERACTION_END,
    INTERACTION_INDEX,
    INTERACTION_START,
    PHASE,
    PHASE_INTERACTION,
    PHASE_POST_INTERACTION,
    PHASE_PRE_INTERACTION,
    PHASE_UNASSIGNED,
    PRE_START,
)
from plato_lerobot.worlds.lerobot_envs import object_noise_scale
from plato_lerobot.worlds.registry import WORLDS

logger = logging.getLogger(__name__)


MAX_INTERACTION_LENGTH_2D = WORLDS["block2d"].max_interaction_length  # 80


MAX_INTERACTION_LENGTH_3D = WORLDS["block3d_flat"].max_interaction_length  # 100


FALSE_CONTACT_MAX_LENGTH = 10  # raw steps (1 s): false contacts are short blips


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
