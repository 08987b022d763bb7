"""Pre/post-processors shared by the three policies: LeRobot's default pipeline pair.

Rename -> batch -> device -> normalise (robot state, object state and goal; the goal with the
object state's statistics unless ``goal_statistics="goal"``; a constant feature with std 1), and
unnormalise -> cpu. The goal is not batched by LeRobot's batch step when it
is 1-D (LeRobot 0.6.1 batches only state, environment state and images); the policy broadcasts
it itself.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from lerobot.configs import PreTrainedConfig
from lerobot.processor import PolicyAction, PolicyProcessorPipeline, make_default_pre_post_processors

from plato_lerobot.features import ACTION, OBS_ENV_STATE, OBS_GOAL, OBS_STATE


def normalising_stats(stats: dict | None, goal_statistics: str) -> dict | None:
    """The statistics every policy normalises with: the dataset's, goal rule applied, constants guarded.

    Used for the processors (saved with the checkpoint, so lerobot-eval normalises the world's goal
    the same way), for the training windows and for hindsight goals, so all three agree.
    """
    return guard_constant_features(goal_normalising_stats(stats, goal_statistics))


def goal_normalising_stats(stats: dict | None, goal_statistics: str) -> dict | None:
    """The dataset statistics with the goal's replaced by the object state's (``goal_statistics="object_state"``,
    docs/training.md, "Goal statistics")."""
    if stats is None or goal_statistics == "goal" or OBS_ENV_STATE not in stats:
        return stats
    return {**stats, OBS_GOAL: dict(stats[OBS_ENV_STATE])}


MIN_STD = 1e-6  # a feature whose dataset std is below this is constant: normalise it with std 1


def guard_constant_features(stats: dict | None) -> dict | None:
    """``stats`` with std 1 where a feature is constant in the data (std < ``MIN_STD``).

    LeRobot normalises with ``(x - mean) / (std + 1e-8)``. For a constant feature (the 3D worlds'
    waypoint roll is always pi) the float32 mean can miss the constant by ~1e-5 (Playroom3D's smoke
    play: mean 3.1416004 for pi), which that turns into a normalised value of about -700 and NaN
    losses within two steps. With std 1 the feature normalises to ~0, as intended (the released code
    sets such a std to 1 too). Stats where no feature is constant are returned unchanged.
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
    return make_default_pre_post_processors(
        config, normalising_stats(dataset_stats, config.goal_statistics), normalizer_device=config.device
    )


POSE_AXES = ("x", "y", "z", "roll", "pitch", "yaw")  # waypoint entries target_<axis> that mirror a robot pose entry


def pose_pairs(robot_names: list[str], action_names: list[str]) -> list[tuple[int, int]]:
    """(action entry, robot state entry) of every waypoint pose entry and the robot's pose entry it
    mirrors: ``target_x`` and ``x`` (Block2D's ego) or ``ee_x`` (the Panda's end-effector), up to yaw."""
    pairs = []
    for j, name in enumerate(action_names):
        axis = name.removeprefix("target_")
        if name.startswith("target_") and axis in POSE_AXES:
            robot = next((n for n in (axis, f"ee_{axis}") if n in robot_names), None)
            if robot is not None:
                pairs.append((j, robot_names.index(robot)))
    return pairs


def stay_action_map(pairs: list[tuple[int, int]], stats: dict, robot_dim: int, action_dim: int) -> tuple:
    """(M, b) such that ``robot_n @ M.T + b`` is, in normalised action units, the waypoint at the
    robot's current pose on the ``pairs`` entries and 0 on the others (``residual_pose``).

    With a = s on a pose entry: a_n = (s - mu_a) / std_a = s_n std_s / std_a + (mu_s - mu_a) / std_a.
    """
    robot, action = stats[OBS_STATE], stats[ACTION]
    mu_s, std_s = (np.asarray(robot[k], dtype=np.float64).reshape(-1) for k in ("mean", "std"))
    mu_a, std_a = (np.asarray(action[k], dtype=np.float64).reshape(-1) for k in ("mean", "std"))
    matrix, offset = np.zeros((action_dim, robot_dim)), np.zeros(action_dim)
    for j, i in pairs:
        matrix[j, i] = std_s[i] / std_a[j]
        offset[j] = (mu_s[i] - mu_a[j]) / std_a[j]
    return torch.tensor(matrix, dtype=torch.float32), torch.tensor(offset, dtype=torch.float32)
