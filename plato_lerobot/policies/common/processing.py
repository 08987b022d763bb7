"""Pre/post-processors shared by the three policies: LeRobot's default pipeline pair.

Rename -> batch -> device -> normalise (robot state, object state and goal; the goal with the
object state's statistics unless ``goal_statistics="goal"``), and unnormalise -> cpu. The goal is not batched by LeRobot's batch step when it
is 1-D (LeRobot 0.6.1 batches only state, environment state and images); the policy broadcasts
it itself.
"""

from __future__ import annotations

from typing import Any

import torch
from lerobot.configs import PreTrainedConfig
from lerobot.processor import PolicyAction, PolicyProcessorPipeline, make_default_pre_post_processors

from plato_lerobot.features import OBS_ENV_STATE, OBS_GOAL


def goal_normalising_stats(stats: dict | None, goal_statistics: str) -> dict | None:
    """The dataset statistics with the goal's replaced by the object state's (``goal_statistics="object_state"``).

    Used for the processors (saved with the checkpoint, so lerobot-eval normalises the world's goal
    the same way) and for the training windows; docs/training.md, "Goal statistics".
    """
    if stats is None or goal_statistics == "goal" or OBS_ENV_STATE not in stats:
        return stats
    return {**stats, OBS_GOAL: dict(stats[OBS_ENV_STATE])}


def make_play_pre_post_processors(
    config: PreTrainedConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    stats = goal_normalising_stats(dataset_stats, config.goal_statistics)
    return make_default_pre_post_processors(config, stats, normalizer_device=config.device)
