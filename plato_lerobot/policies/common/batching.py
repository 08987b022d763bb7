"""Normalised in-memory frames and the gather of sampled indices into training windows.

Normalisation goes through LeRobot's own ``NormalizerProcessorStep`` with the policy's
features, ``normalization_mapping`` and the dataset statistics, i.e. the very step the
preprocessor applies at evaluation. Goals are object states of the dataset normalised with
the ``observation.goal`` statistics, because at evaluation the world's goal arrives as
``observation.goal`` and is normalised with those.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from lerobot.processor import NormalizerProcessorStep, TransitionKey, create_transition
from torch import Tensor

from plato_lerobot.features import ACTION, OBS_ENV_STATE, OBS_GOAL, OBS_STATE
from plato_lerobot.policies.common.config import PlayConfig
from plato_lerobot.policies.common.sampler import PlayFrames, action_changepoints

CHANGEPOINT = "changepoint"  # in-memory only: see Windows


@dataclass
class Windows:
    """Normalised training windows: robot (B, T, r), objects (B, T, o), goal (B, g), action (B, T, a).

    ``changepoint`` (B, T) marks frames whose action differs from the previous frame's (or that
    start an episode): the frames a copy-the-previous-action policy gets wrong.
    """

    robot: Tensor
    objects: Tensor
    goal: Tensor
    action: Tensor
    changepoint: Tensor

    @property
    def states(self) -> Tensor:
        """(B, T, r + o): what the posterior encodes (actions are never encoded; docs/reference.md, 'Features')."""
        return torch.cat([self.robot, self.objects], dim=-1)


class NormalisedFrames:
    """Every frame of the dataset, normalised once; gathers windows by global frame index."""

    def __init__(self, frames: PlayFrames, config: PlayConfig, stats: dict):
        check_shapes(frames, config)
        step = NormalizerProcessorStep(
            features={**config.input_features, **config.output_features},
            norm_map=config.normalization_mapping,
            stats=stats,
        )
        env_state = torch.from_numpy(frames.env_state)
        observation = {OBS_STATE: torch.from_numpy(frames.state), OBS_ENV_STATE: env_state, OBS_GOAL: env_state}
        out = step(create_transition(observation=observation, action=torch.from_numpy(frames.action)))
        normalised = {
            key: clip_inputs(value, config.input_clip) for key, value in out[TransitionKey.OBSERVATION].items()
        }
        self.tensors = {
            OBS_STATE: normalised[OBS_STATE],
            OBS_ENV_STATE: normalised[OBS_ENV_STATE],
            OBS_GOAL: normalised[OBS_GOAL],
            ACTION: out[TransitionKey.ACTION],
            CHANGEPOINT: torch.from_numpy(action_changepoints(frames.action, frames.offsets)),
        }

    def to(self, device: torch.device) -> NormalisedFrames:
        if self.tensors[OBS_STATE].device != device:
            self.tensors = {key: value.to(device) for key, value in self.tensors.items()}
        return self

    def windows(self, window: np.ndarray, goal: np.ndarray) -> Windows:
        device = self.tensors[OBS_STATE].device
        index = torch.from_numpy(window).to(device)
        return Windows(
            robot=self.tensors[OBS_STATE][index],
            objects=self.tensors[OBS_ENV_STATE][index],
            goal=self.tensors[OBS_GOAL][torch.from_numpy(goal).to(device)],
            action=self.tensors[ACTION][index],
            changepoint=self.tensors[CHANGEPOINT][index],
        )


def clip_inputs(normalised: Tensor, bound: float) -> Tensor:
    """``normalised`` clamped to +-``bound`` std (``input_clip``; 0: unchanged)."""
    return normalised.clamp(-bound, bound) if bound > 0 else normalised


def check_shapes(frames: PlayFrames, config: PlayConfig) -> None:
    """The dataset's columns must have the widths the policy was configured (or trained) with."""
    widths = {
        OBS_STATE: (frames.state.shape[1], config.robot_dim),
        OBS_ENV_STATE: (frames.env_state.shape[1], config.object_dim),
        ACTION: (frames.action.shape[1], config.action_dim),
    }
    wrong = {key: pair for key, pair in widths.items() if pair[0] != pair[1]}
    if wrong:
        detail = ", ".join(f"'{key}' dataset {data} vs policy {policy}" for key, (data, policy) in wrong.items())
        raise ValueError(f"feature shapes mismatch between the dataset and the policy: {detail}.")
