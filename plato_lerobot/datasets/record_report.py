"""What a recording holds, for people: its dataset card's body and the summary printed at the end."""

from __future__ import annotations

from collections import Counter

import numpy as np

from plato_lerobot import features as F
from plato_lerobot.datasets.record import RecordingStats


def primitive_counts(dataset) -> Counter:
    """How many times each primitive (LeRobot task) was played: runs of equal task index per episode."""
    columns = dataset.hf_dataset.with_format("numpy")
    tasks, episodes = columns["task_index"], columns["episode_index"]
    starts = np.flatnonzero(np.r_[True, (tasks[1:] != tasks[:-1]) | (episodes[1:] != episodes[:-1])])
    names = {int(i): name for name, i in zip(dataset.meta.tasks.index, dataset.meta.tasks["task_index"], strict=True)}
    return Counter(names[int(t)] for t in tasks[starts])


def card_body(
    world: str,
    source: str,
    seed: int,
    dataset,
    action_labels: str | None = None,
    hub: bool = False,
    world_kwargs: dict | None = None,
    kind_weights: dict[str, float] | None = None,
) -> str:
    """What was recorded and how to train on it; ``hub`` names repo ids only (no local folder)."""
    counts = primitive_counts(dataset)
    hours = dataset.meta.total_frames / F.FPS / 3600
    labels = f"; **action labels:** {action_labels}" if action_labels else ""
    labels += "".join(f"; **{key}:** {value}" for key, value in sorted((world_kwargs or {}).items()))
    if kind_weights:
        labels += "; **primitive kind weights:** " + ", ".join(f"{k} x{w:g}" for k, w in kind_weights.items())
    lines = [
        "## This dataset",
        f"- **World:** `{world}`; **source:** {source} play; **seed:** {seed}{labels}",
        f"- **Episodes:** {dataset.meta.total_episodes}; **frames:** {dataset.meta.total_frames} ({hours:.2f} h at {F.FPS} Hz)",
        "- **Primitives (LeRobot tasks) and how often they were played:** "
        + ", ".join(f"`{name}` {count}" for name, count in counts.most_common()),
        "",
        "## Train on it",
        "Segment the play into interactions first (adds `contact_smoothed`, `interaction_index`, `phase`, ranges and `observation.goal`):",
        "```bash",
        *train_commands(dataset, hub),
        "```",
    ]
    return "\n".join(lines)


def train_commands(dataset, hub: bool) -> list[str]:
    """Segment, then train: on local folders for the local card, on Hub repo ids for the pushed one."""
    segmented = f"{dataset.repo_id}_segmented"
    if hub:
        return [
            f"plato-segment --input-repo-id {dataset.repo_id} --output-repo-id {segmented} --push-to-hub",
            f"lerobot-train --policy.type=plato --dataset.repo_id={segmented}",
        ]
    return [
        f"plato-segment --input {dataset.root} --output {dataset.root}_segmented",
        f"lerobot-train --policy.type=plato --dataset.repo_id={segmented} --dataset.root={dataset.root}_segmented",
    ]


def print_summary(stats: RecordingStats, dataset, seconds: float) -> None:
    hours = stats.frames / F.FPS / 3600
    print(
        f"\nRecorded {stats.episodes} episodes, {stats.frames} frames ({hours:.2f} h of play), "
        f"{stats.interactions} contact runs, in {seconds:.1f} s ({stats.frames / max(seconds, 1e-9):,.0f} frames/s)."
    )
    for name, count in stats.primitives.most_common():
        print(f"  {name:<20} {count:>5}")
    print(
        f"Dataset: {dataset.root} ({dataset.meta.total_episodes} episodes, {dataset.meta.total_frames} frames in total)"
    )
