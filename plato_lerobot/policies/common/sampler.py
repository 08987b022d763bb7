"""In-memory samplers of training windows, exact to the released code (docs/reference.md, "Window sampling").

LeRobot hands a policy fixed-offset windows only, and long windows through ``LeRobotDataset``
cost tens of ms per item; PLATO's windows have per-interaction offsets. So the policy reads
the segmented dataset's low-dimensional columns from its parquet files once, and these
samplers draw *global frame indices* (vectorised numpy); :mod:`.batching` gathers them.

Everything here is index arithmetic on episode-relative ranges (the columns of
``features.py``), so a test can compare it with a straightforward reference implementation.
"""

from __future__ import annotations

import json
import logging
import shlex
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from plato_lerobot.datasets.frames import read_columns
from plato_lerobot.datasets.integrity import NonFiniteDataError, non_finite_message
from plato_lerobot.features import (
    ACTION,
    GOAL_END,
    INTERACTION_END,
    INTERACTION_INDEX,
    INTERACTION_START,
    OBS_ENV_STATE,
    OBS_GOAL,
    OBS_STATE,
    PRE_START,
    SEGMENTATION_COLUMNS,
)
from plato_lerobot.policies.common.config import GOAL_MODES, MID_CONTACT_GOALS

FRAME_COLUMNS = ("index", "episode_index", OBS_STATE, OBS_ENV_STATE, ACTION)
RANGE_COLUMNS = (INTERACTION_INDEX, PRE_START, INTERACTION_START, INTERACTION_END, GOAL_END)

logger = logging.getLogger(__name__)


class NotSegmentedError(ValueError):
    """The dataset lacks the columns of the segmentation transform."""


@dataclass
class PlayFrames:
    """The columns a sampler needs, as flat arrays in global ``index`` order.

    ``offsets`` (E + 1,): episode ``e`` owns frames ``[offsets[e], offsets[e + 1])``.
    """

    offsets: np.ndarray
    state: np.ndarray
    env_state: np.ndarray
    action: np.ndarray
    ranges: dict[str, np.ndarray]

    @property
    def episode_lengths(self) -> np.ndarray:
        return np.diff(self.offsets)

    def goal_frames(self, rule: str) -> np.ndarray:
        """Every frame's goal frame under a ``mid_contact_goal`` rule (:func:`mid_contact_goals`)."""
        start, end = self.ranges[INTERACTION_START], self.ranges[INTERACTION_END]
        return mid_contact_goals(self.offsets, start, end, self.action, rule)

    @classmethod
    def from_root(cls, root: Path | str, features: dict, repo_id: str = "") -> PlayFrames:
        """Read a segmented LeRobotDataset's parquet files (low-dimensional columns only), every episode.

        A run asked for some episodes only (``--dataset.episodes``, ``--dataset.eval_split``) is refused
        by :func:`refuse_episode_selection`: the selection does not reach here.
        A parquet file that cannot be read is named, with the fix, before any is read
        (:func:`plato_lerobot.datasets.integrity.require_readable`), and so is a NaN or inf in a
        state or action column (``NonFiniteDataError``).
        """
        require_segmented(features, root, repo_id)
        refuse_episode_selection(root, repo_id)
        read, offsets = read_columns(root, list(FRAME_COLUMNS + RANGE_COLUMNS), repo_id)
        frames = cls(
            offsets=offsets,
            state=read[OBS_STATE].astype(np.float32),
            env_state=read[OBS_ENV_STATE].astype(np.float32),
            action=read[ACTION].astype(np.float32),
            ranges={key: read[key].astype(np.int64).reshape(-1) for key in RANGE_COLUMNS},
        )
        columns = {OBS_STATE: frames.state, OBS_ENV_STATE: frames.env_state, ACTION: frames.action}
        if problem := non_finite_message(repo_id or root, columns, read["episode_index"]):
            raise NonFiniteDataError(problem)  # before a step: a NaN frame makes the whole model NaN
        return frames


def require_segmented(features: dict, root: Path | str, repo_id: str = "") -> None:
    """Raise :class:`NotSegmentedError`, naming the command to run, unless the columns exist."""
    missing = [key for key in SEGMENTATION_COLUMNS + (OBS_GOAL,) if key not in features]
    if missing:
        raise NotSegmentedError(
            f"dataset {repo_id or root} is not segmented (no columns {missing}): run "
            f"`plato-segment --input {root} --output <new root>` (python -m plato_lerobot.scripts.plato_segment) "
            "and train on its output."
        )


class EpisodeSelectionError(ValueError):
    """lerobot-train was asked to train on some episodes only, which the sampler cannot see."""


def episode_selection(argv: Sequence[str] | None = None) -> tuple[str, str] | None:
    """This run's ``--dataset.episodes`` or non-zero ``--dataset.eval_split``, as (option, value); None if unset.

    LeRobot applies both to the ``LeRobotDataset`` it loads frames from, but ``make_policy`` hands
    the policy only the dataset's metadata (every episode, every episode's stats), so the
    selection never reaches :meth:`PlayFrames.from_root`. The command line, and the
    ``--config_path`` file a resumed run reads it from, are the only places it shows.
    """
    from lerobot.configs.parser import parse_arg

    args = sys.argv[1:] if argv is None else list(argv)
    from_file = config_file_section(parse_arg("config_path", args), "dataset")
    for name, is_unset in (("episodes", _episodes_unset), ("eval_split", _split_unset)):
        value = parse_arg(f"dataset.{name}", args)
        if value is None and from_file.get(name) is not None:
            value = json.dumps(from_file[name])
        if value is not None and not is_unset(value):
            return f"--dataset.{name}", value
    return None


def _episodes_unset(value: str) -> bool:
    return value.strip().lower() in ("", "null", "none")


def _split_unset(value: str) -> bool:
    try:
        return float(value) == 0.0
    except ValueError:
        return False  # LeRobot refuses it itself; here it is a selection all the same


def config_file_section(path: str | None, name: str) -> dict:
    """The ``name`` section (``dataset``, ``env``) of a ``--config_path`` file, or {} when there is none."""
    if not path or not Path(path).is_file():
        return {}
    import yaml  # parses JSON too

    try:
        config = yaml.safe_load(Path(path).read_text())
    except yaml.YAMLError:
        return {}  # LeRobot reports an unreadable config itself
    section = config.get(name) if isinstance(config, dict) else None
    return section if isinstance(section, dict) else {}


def refuse_episode_selection(root: Path | str, repo_id: str = "") -> None:
    """Raise :class:`EpisodeSelectionError` with the commands that train on the subset instead."""
    selection = episode_selection()
    if selection is None:
        return
    option, value = selection
    repo_id = repo_id or f"local/{Path(root).name}"
    if option == "--dataset.episodes":
        split, splits = "subset", {"subset": _episode_list(value)}
    else:
        split, splits = "train", {"train": round(1.0 - float(value), 6), "val": float(value)}
    new_root = f"{root}_split"
    edit = [
        "lerobot-edit-dataset",
        "--repo_id",
        repo_id,
        "--root",
        str(root),
        "--new_root",
        new_root,
        "--operation.type",
        "split",
        "--operation.splits",
        json.dumps(splits),
    ]
    raise EpisodeSelectionError(
        f"lerobot-train {option}={value} cannot be honoured by a policy that draws its own training samples: LeRobot "
        f"applies it to the frames it loads, but the policy draws from every episode of {repo_id} on disk (lerobot-train "
        "passes it the dataset's metadata, never the selection). Make the subset a dataset of its own and train on it, "
        f"without {option}:\n"
        f"  {shlex.join(edit)}\n"
        f"  lerobot-train ... --dataset.repo_id={repo_id}_{split} --dataset.root={new_root}/{split}"
    )


def _episode_list(value: str) -> list[int] | str:
    import yaml

    try:
        parsed = yaml.safe_load(value)
    except yaml.YAMLError:
        return value
    return [int(e) for e in parsed] if isinstance(parsed, list) else value


@dataclass
class InteractionDraw:
    """Global frame indices of one batch of PLATO samples."""

    interaction: np.ndarray  # (B,) row of the interaction table
    window: np.ndarray  # (B, H) tau^(i)
    pre_window: np.ndarray  # (B, H) tau^(-)
    goal: np.ndarray  # (B,) goal of tau^(i)
    pre_goal: np.ndarray  # (B,) goal of tau^(-) (equal to ``goal`` in the paper mode)


class InteractionSampler:
    """PLATO's sampler: ``NpInteractionDataset._get_batch`` with ``--do_initiation``.

    Per sample: an interaction uniformly over all interactions; soft boundary
    ``cs' = max(cs - S, start)``, ``ce' = min(ce + S, end)``; tau^(i) starts uniformly in
    ``[cs', max(ce' + 1 - H, cs')]``; tau^(-) in ``[start, max(pe + 1 - H, start)]`` with
    ``pe = min(max(cs - 1 + S_init, start), ce')``; frames past the episode's end repeat its
    last frame. Goal, ``paper`` mode: uniform over ``[last frame of tau^(i), end - 1]`` (the
    post-interaction region up to the next contact, ``end`` being exclusive; never before the
    window's last frame), shared by both windows. ``released_code`` mode: each
    window's own last frame.
    """

    def __init__(
        self,
        frames: PlayFrames,
        horizon: int,
        soft_boundary: int,
        init_soft_boundary: int,
        goal_mode: str,
        mid_contact_goal: str = "as_drawn",
    ):
        if goal_mode not in GOAL_MODES:
            raise ValueError(f"goal_mode must be one of {GOAL_MODES}, got {goal_mode!r}.")
        self.horizon, self.soft_boundary, self.init_soft_boundary = horizon, soft_boundary, init_soft_boundary
        self.goal_mode = goal_mode
        self.goal_frame = None if mid_contact_goal == "as_drawn" else frames.goal_frames(mid_contact_goal)
        table = interaction_table(frames)
        if not len(table["episode"]):
            raise ValueError("the segmented dataset has no interactions: nothing to train PLATO on.")
        self.table = table

    def __len__(self) -> int:
        return len(self.table["episode"])

    def sample(self, rng: np.random.Generator, batch_size: int) -> InteractionDraw:
        t, h, s = self.table, self.horizon, self.soft_boundary
        k = rng.integers(0, len(self), batch_size)
        start, cs, ce, end = t["start"][k], t["cs"][k], t["ce"][k], t["end"][k]
        lo = np.maximum(cs - s, start)
        hi = np.minimum(ce + s, end)
        first = rng.integers(lo, np.maximum(hi + 1 - h, lo) + 1)
        pe = np.minimum(np.maximum(cs - 1 + self.init_soft_boundary, start), hi)
        pre_first = rng.integers(start, np.maximum(pe + 1 - h, start) + 1)
        base, last = t["base"][k], t["length"][k] - 1
        window = clipped_window(first, h, last)
        pre_window = clipped_window(pre_first, h, last)
        if self.goal_mode == "paper":
            goal_lo = window[:, -1]
            goal = rng.integers(goal_lo, np.maximum(end - 1, goal_lo) + 1)
            pre_goal = goal
        else:
            goal, pre_goal = window[:, -1], pre_window[:, -1]
        goal, pre_goal = goal + base, pre_goal + base
        if self.goal_frame is not None:
            goal, pre_goal = self.goal_frame[goal], self.goal_frame[pre_goal]
        b = base[:, None]
        return InteractionDraw(k, window + b, pre_window + b, goal, pre_goal)


def interaction_table(frames: PlayFrames) -> dict[str, np.ndarray]:
    """One row per interaction: episode, its first global frame, length, (start, cs, ce, end).

    An interaction is keyed by ``(episode, interaction_index)``, not by the id alone: LeRobot's
    merge (``lerobot-edit-dataset --operation.type merge``, ``aggregate_datasets``) keeps each
    source's ids, so two merged datasets both hold ids ``0..``; keyed by id, 25 interactions
    became 13. The ranges are read from the interaction's first frame (every phase-0/1 frame
    carries them), so a subset of episodes or non-contiguous ids (LeRobot's delete and split
    keep the values too) need no special care. Rows are ordered by episode, then id.
    """
    ids = frames.ranges[INTERACTION_INDEX]
    owned = np.flatnonzero(ids >= 0)
    episode_of = np.searchsorted(frames.offsets, owned, side="right") - 1
    order = np.lexsort((owned, ids[owned], episode_of))  # by episode, then id, then frame
    episode_sorted, id_sorted = episode_of[order], ids[owned][order]
    new = np.ones(len(order), bool)  # the first frame of each (episode, id) group
    new[1:] = (episode_sorted[1:] != episode_sorted[:-1]) | (id_sorted[1:] != id_sorted[:-1])
    first, episode = owned[order][new], episode_sorted[new]
    return {
        "episode": episode,
        "base": frames.offsets[episode],
        "length": frames.episode_lengths[episode],
        "start": frames.ranges[PRE_START][first],
        "cs": frames.ranges[INTERACTION_START][first],
        "ce": frames.ranges[INTERACTION_END][first],
        "end": frames.ranges[GOAL_END][first],
    }


@dataclass
class WindowDraw:
    """Global frame indices of one batch of fixed-H windows; goal = last frame."""

    window: np.ndarray  # (B, H)
    goal: np.ndarray  # (B,)


class WindowSampler:
    """Play-LMP / Play-GCBC windows of H steps inside one episode (``NpDataset``).

    An episode of length L has ``n = L - H`` start positions ``[0, n - 1]``: the released windows
    never cross an episode boundary and never reach its last frame. An episode of H frames or fewer
    has none and is never drawn (Playroom3D's play had seven, of 16-22 frames, ended by a block
    falling through the desk; given one start each they took 67 % of the draws under the
    released weighting). ``released_code``: episode drawn with probability proportional to 1 / n
    (the code's inverse weighting), so short episodes are over-sampled; ``uniform``: proportional
    to n, i.e. every window equally likely. The goal is the window's last frame (hindsight relabelling),
    or the frame a ``mid_contact_goal`` rule moves it to (:func:`mid_contact_goals`).
    """

    def __init__(self, frames: PlayFrames, horizon: int, mode: str, mid_contact_goal: str = "as_drawn"):
        self.goal_frame = None if mid_contact_goal == "as_drawn" else frames.goal_frames(mid_contact_goal)
        lengths = frames.episode_lengths
        self.horizon, self.offsets, self.lengths = horizon, frames.offsets, lengths
        self.n_starts = np.maximum(lengths - horizon, 0)
        if not self.n_starts.any():
            raise ShortEpisodesError(
                f"no episode of the dataset is longer than the {horizon}-frame window (the longest has "
                f"{lengths.max()} frames): record longer episodes, or train with a smaller --policy.horizon."
            )
        weights = self.n_starts.astype(np.float64)
        if mode == "released_code":
            weights = np.divide(1.0, weights, out=np.zeros_like(weights), where=weights > 0)
        self.probabilities = weights / weights.sum()
        report_window_draw(lengths, self.n_starts, self.probabilities, horizon, mode)

    def sample(self, rng: np.random.Generator, batch_size: int) -> WindowDraw:
        episode = rng.choice(len(self.lengths), size=batch_size, p=self.probabilities)
        first = rng.integers(0, self.n_starts[episode])
        window = first[:, None] + np.arange(self.horizon) + self.offsets[episode][:, None]
        goal = window[:, -1] if self.goal_frame is None else self.goal_frame[window[:, -1]]
        return WindowDraw(window, goal)


def mid_contact_goals(
    offsets: np.ndarray, start: np.ndarray, end: np.ndarray, action: np.ndarray, rule: str
) -> np.ndarray:
    """Global frame -> the frame a goal drawn there stands for under ``rule`` (``mid_contact_goal``).

    ``offsets`` are the episode boundaries, ``start`` / ``end`` every frame's ``interaction_start`` /
    ``interaction_end`` (episode-relative, -1 outside an interaction), ``action`` the waypoint labels.
    Only frames inside a contact run (``start <= frame < end``) move:

    * ``contact_end``: to the first frame after the run (the episode's last frame where the run
      reaches it);
    * ``stage_end``: to the run's last changepoint (the frame where the label last switches while in
      contact: a primitive's retreat or release starts there, so it is the state the primitive's
      work leaves, as the evaluation's goals are made) when the frame lies before it; frames from
      that changepoint on, and runs without one, stay;
    * ``as_drawn``: nowhere (the released rule).

    Why: a goal drawn mid-contact shows the object caught mid-motion while the window's labels still
    push on, which teaches a policy to carry on past a goal it has reached (docs/notes.md, "Goals
    caught mid-contact").
    """
    if rule not in MID_CONTACT_GOALS:
        raise ValueError(f"mid_contact_goal must be one of {MID_CONTACT_GOALS}, got {rule!r}.")
    frame = np.arange(int(offsets[-1]))
    if rule == "as_drawn":
        return frame
    lengths = np.diff(offsets)
    episode = np.repeat(np.arange(len(lengths)), lengths)
    base = offsets[episode]
    inside = (start >= 0) & (start <= frame - base) & (frame - base < end)
    if rule == "contact_end":
        return np.where(inside, base + np.minimum(end, lengths[episode] - 1), frame)
    latest_change = np.maximum.accumulate(np.where(action_changepoints(action, offsets), frame, 0))
    run_last = np.where(inside, base + end - 1, frame)  # the run's last frame, for frames inside one
    stage_end = latest_change[run_last]
    moves = inside & (stage_end > frame) & (stage_end >= base + start)
    return np.where(moves, stage_end, frame)


def action_changepoints(action: np.ndarray, offsets: np.ndarray, tolerance: float = 1e-3) -> np.ndarray:
    """(N,) True where a frame's action differs from the previous frame's, or an episode starts."""
    changed = np.r_[True, np.any(np.abs(np.diff(action, axis=0)) > tolerance, axis=1)]
    changed[offsets[:-1]] = True
    return changed


class ShortEpisodesError(ValueError):
    """No episode of the dataset holds one fixed-H window."""


def report_window_draw(lengths: np.ndarray, starts: np.ndarray, probabilities: np.ndarray, horizon: int, mode: str):
    """Warn about episodes too short to draw from, and about a draw that a few episodes dominate.

    Under ``released_code`` an episode's draw probability grows as it gets shorter, so a few short
    episodes can take most of the batch: warned when the episodes that get half of the draws hold
    under 5 % of the windows.
    """
    short = starts == 0
    if short.any():
        logger.warning(
            "%d of %d episodes (%d frames) have %d frames or fewer: no %d-frame window fits in them, none is drawn.",
            short.sum(),
            len(lengths),
            lengths[short].sum(),
            horizon,
            horizon,
        )
    order = np.argsort(-probabilities, kind="stable")
    dominant = order[: int(np.searchsorted(np.cumsum(probabilities[order]), 0.5)) + 1]
    share = starts[dominant].sum() / starts.sum()
    if share < 0.05:
        logger.warning(
            "window_sampling=%s: %d of %d episodes (%.1f %% of the windows; %d-%d frames long) get %.0f %% of the draws. "
            "--policy.window_sampling=uniform draws every window equally.",
            mode,
            len(dominant),
            len(lengths),
            100 * share,
            lengths[dominant].min(),
            lengths[dominant].max(),
            100 * probabilities[dominant].sum(),
        )


def clipped_window(first: np.ndarray, horizon: int, last: np.ndarray) -> np.ndarray:
    """(B, H) episode-relative indices ``first + [0, H)``, clipped to the episode's last frame."""
    return np.minimum(first[:, None] + np.arange(horizon), np.asarray(last)[:, None])
