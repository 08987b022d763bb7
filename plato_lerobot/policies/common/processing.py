"""Pre/post-processors shared by the three policies: LeRobot's default pipeline pair.

Rename -> batch -> device -> normalise (states, object states, goals, each with its own
statistics), and unnormalise -> cpu. The goal is not batched by LeRobot's batch step when it
is 1-D (LeRobot 0.6.1 batches only state, environment state and images); the policy broadcasts
it itself.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from lerobot.configs import PreTrainedConfig
from lerobot.processor import PolicyAction, PolicyProcessorPipeline, make_default_pre_post_processors


MIN_STD = 1e-6  # a feature whose dataset std is below this is constant: normalise it with std 1


def guard_constant_features(stats: dict | None) -> dict | None:
    """``stats`` with std 1 where a feature is constant in the data (std < ``MIN_STD``).

    LeRobot normalises with ``(x - mean) / (std + 1e-8)``. For a constant feature (the 3D worlds'
    waypoint roll is always pi) the float32 mean can miss the constant by ~1e-5 (Playroom3D's smoke
    play: mean 3.1416004 for pi), which that turns into a normalised value of about -700 and NaN
    losses within two steps. With std 1 the feature normalises to ~0, as intended. Training
    (``NormalisedFrames``) and the processors saved with a checkpoint both use this, so train and
    evaluation normalise alike; stats where no feature is constant are returned unchanged.
    """
    if not stats:
        return stats
    guarded = {}
    for key, entry in stats.items():
        std = entry.get("std") if isinstance(entry, dict) else None
        if std is None:
            guarded[key] = entry
            continue
        if isinstance(std, torch.Tensor):
            new = torch.where(std < MIN_STD, torch.ones_like(std), std)
        else:
            std = np.asarray(std)
            new = np.where(std < MIN_STD, np.ones_like(std), std)
        guarded[key] = {**entry, "std": new}
    return guarded


def make_play_pre_post_processors(
    config: PreTrainedConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    return make_default_pre_post_processors(config, guard_constant_features(dataset_stats), normalizer_device=config.device)
