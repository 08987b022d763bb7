"""``gc_act`` / ``gc_diffusion`` training samples built from the dataset's columns in memory.

LeRobot's loader builds one ACT or Diffusion Policy sample by querying the dataset once per
delta key (ACT's 20-step action chunk; Diffusion's two observation frames of robot state, object
state and goal, and its 16-step action chunk). On one CPU core that costs 4-14 ms per frame, almost
all of it in ``datasets``' copy of the features on every query (docs/benchmark.md, "LeRobot's
policies on a CPU"): 30-70 % of a training step at low-dimensional state. With
``chunks_from_memory`` (default) the config asks LeRobot for single frames (no delta timestamps),
and :class:`MemoryChunks` builds the same sample from the columns it read once, when lerobot-train
built the policy:

* the same frames: frame ``t + d`` for every delta ``d``, clamped to ``t``'s episode, and the same
  ``action_is_pad`` (``t + d`` outside the episode), as LeRobot's ``_get_query_indices``;
* the same numbers: LeRobot's ``NormalizerProcessorStep`` with the policy's statistics and
  normalisation modes, and the goal appended to the object state as :class:`AppendGoalStep` does.

A test holds a batch from memory equal to LeRobot's loader followed by the policy's preprocessor.

``windows_per_frame`` k > 1 trains on k samples per loaded frame: the B frames LeRobot's sampler
delivered, then (k - 1) x B more drawn uniformly from the frames that sampler draws from (each
episode without its last ``drop_n_last_frames``), as the play methods' windows per frame. k = 1
trains on exactly the frames, goals and noise that LeRobot's own loader would give.

``changepoint_weight`` w != 1 draws all k x B frames with a frame whose action differs from the
previous frame's (a stage or an episode starts) w times as likely as any other, the loaded frames
only seeding the draw. That is the chunk losses' form of the play methods' changepoint weight: there
such a frame's loss counts w times in its window's mean; here its chunk is drawn w times as often,
which in expectation weights the batch mean the same way, with LeRobot's ACT and Diffusion losses
left as they are.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from lerobot.processor import NormalizerProcessorStep, TransitionKey, create_transition
from torch import Tensor

from plato_lerobot.datasets.frames import read_columns
from plato_lerobot.datasets.integrity import NonFiniteDataError, non_finite_message
from plato_lerobot.features import ACTION, OBS_ENV_STATE, OBS_GOAL, OBS_STATE
from plato_lerobot.policies.common.batching import action_changepoints

OBSERVATIONS = (OBS_STATE, OBS_ENV_STATE, OBS_GOAL)


class MemoryChunks:
    """Every frame's normalised robot state, object state, goal and action, and its episode's bounds."""

    def __init__(self, root: Path | str, config, stats: dict):
        columns, offsets = read_columns(root, ["episode_index", *OBSERVATIONS, ACTION])
        episode = columns.pop("episode_index")
        if problem := non_finite_message(root, columns, episode):
            raise NonFiniteDataError(problem)  # LeRobot's loader would hand these frames to the model as they are
        lengths = np.diff(offsets)
        self.first = np.repeat(offsets[:-1], lengths).astype(np.int64)  # each frame's episode start
        self.end = np.repeat(offsets[1:], lengths).astype(np.int64)  # and its end (exclusive)
        drop = int(getattr(config, "drop_n_last_frames", 0))
        self.drawable = np.flatnonzero(np.arange(len(episode)) < self.end - drop)  # LeRobot's sampler's frames
        changes = action_changepoints(columns[ACTION], offsets)[self.drawable]
        self.changepoint_share = float(changes.mean())
        self.changepoint_weight = float(config.changepoint_weight)
        self.cumulative_weight = np.cumsum(np.where(changes, self.changepoint_weight, 1.0))
        features = {key: config.input_features[key] for key in OBSERVATIONS}
        features[ACTION] = config.output_features[ACTION]
        normalise = NormalizerProcessorStep(features=features, norm_map=config.normalization_mapping, stats=stats)
        tensors = {key: torch.from_numpy(columns[key].astype(np.float32)) for key in (*OBSERVATIONS, ACTION)}
        out = normalise(
            create_transition(observation={key: tensors[key] for key in OBSERVATIONS}, action=tensors[ACTION])
        )
        observation = out[TransitionKey.OBSERVATION]
        self.state, self.objects, self.goal = (observation[key] for key in OBSERVATIONS)
        self.action = out[TransitionKey.ACTION]
        self.observation_deltas = config.chunk_observation_deltas
        self.action_deltas = config.chunk_action_deltas

    def frames(self, anchors: np.ndarray, deltas: list[int] | None) -> tuple[Tensor, Tensor]:
        """Frame indices ``t + d`` clamped to ``t``'s episode, (B,) without deltas or (B, len(deltas)), and
        which of them fell outside it (LeRobot's ``<key>_is_pad``)."""
        if deltas is None:
            return torch.from_numpy(anchors), torch.zeros(len(anchors), dtype=torch.bool)
        wanted = anchors[:, None] + np.asarray(deltas, dtype=np.int64)[None, :]
        first, end = self.first[anchors, None], self.end[anchors, None]
        pad = (wanted < first) | (wanted >= end)
        return torch.from_numpy(np.clip(wanted, first, end - 1)), torch.from_numpy(pad)

    def draw_anchors(self, loaded: np.ndarray, rng: np.random.Generator, windows_per_frame: int) -> np.ndarray:
        """The training frames for ``loaded`` (B,): with changepoint weight 1 the loaded frames, then
        ``(windows_per_frame - 1) x B`` more drawn uniformly (none drawn, and ``rng`` untouched, for 1: the goals
        and noise drawn next are those of LeRobot's loader); otherwise ``windows_per_frame x B`` weighted draws."""
        if self.changepoint_weight != 1.0:
            return self.weighted_draw(rng, windows_per_frame * len(loaded))
        if windows_per_frame == 1:
            return loaded
        extra = rng.choice(self.drawable, size=(windows_per_frame - 1) * len(loaded))
        return np.concatenate([loaded, extra]).astype(np.int64)

    def weighted_draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` drawable frames, a changepoint ``changepoint_weight`` times as likely as another frame."""
        at = np.searchsorted(self.cumulative_weight, rng.random(n) * self.cumulative_weight[-1], side="right")
        return self.drawable[np.minimum(at, len(self.drawable) - 1)]

    def batch(self, anchors: np.ndarray) -> dict[str, Tensor]:
        """The preprocessed training batch LeRobot would give for frames ``anchors``: robot state, object state
        with the goal appended (of each observed frame, as the dataset column holds it), action chunk, pads."""
        observed, _ = self.frames(anchors, self.observation_deltas)
        acted, action_is_pad = self.frames(anchors, self.action_deltas)
        return {
            "index": torch.from_numpy(anchors),
            OBS_STATE: self.state[observed],
            OBS_ENV_STATE: torch.cat([self.objects[observed], self.goal[observed]], dim=-1),
            ACTION: self.action[acted],
            "action_is_pad": action_is_pad,
        }
