"""Pre/post-processors shared by the three policies: LeRobot's default pipeline pair.

Rename -> batch -> device -> normalise (states, object states, goals, each with its own
statistics), and unnormalise -> cpu. The goal is not batched by LeRobot's batch step when it
is 1-D (LeRobot 0.6.1 batches only state, environment state and images); the policy broadcasts
it itself.
"""

from __future__ import annotations

from typing import Any

import torch
from lerobot.configs import PreTrainedConfig
from lerobot.processor import PolicyAction, PolicyProcessorPipeline, make_default_pre_post_processors


def make_play_pre_post_processors(
    config: PreTrainedConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    return make_default_pre_post_processors(config, dataset_stats, normalizer_device=config.device)
