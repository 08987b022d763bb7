"""What a segmentation found, for people: the summary printed and put on the card, and the timeline plot of one episode."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from plato_lerobot.datasets.segment import Segmentation, SegmentationParams
from plato_lerobot.features import (
    CONTACT_SMOOTHED,
    INTERACTION_INDEX,
    PHASE,
    PHASE_INTERACTION,
    PHASE_POST_INTERACTION,
    PHASE_PRE_INTERACTION,
    PHASE_UNASSIGNED,
)


def text_histogram(values: np.ndarray, edges: np.ndarray, width: int = 40) -> list[str]:
    """One line per bin ``[lo, hi)``: range, bar, count."""
    counts, _ = np.histogram(values, bins=edges)
    scale = width / max(1, counts.max(initial=0))
    return [
        f"  {int(lo):>4d}-{int(hi) - 1:<4d} {'#' * int(np.ceil(c * scale)):<{width}s} {c}"
        for lo, hi, c in zip(edges[:-1], edges[1:], counts, strict=True)
    ]


def summary(
    result: Segmentation,
    offsets: np.ndarray,
    params: SegmentationParams,
    n_false: int,
    task: np.ndarray | None = None,
) -> str:
    """Human-readable account of what the segmentation found; ``task`` (each frame's primitive) adds how
    the interactions share out among the primitives, and how long each primitive's are."""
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
    if task is not None and len(kept):
        lines += primitive_shares(task[kept.cs], kept.length)
    return "\n".join(lines)


def primitive_shares(primitives: np.ndarray, lengths: np.ndarray) -> list[str]:
    """One line per primitive (the task at an interaction's first frame): how many, what share, how long.

    A rare primitive is one the policies see little of; the share is what ``plato-record --kind-weights``
    changes."""
    lines = ["interactions per primitive (the task at the interaction's first contact frame):"]
    names, counts = np.unique(primitives.astype(str), return_counts=True)
    for name, count in sorted(zip(names, counts, strict=True), key=lambda item: -item[1]):
        own = lengths[primitives.astype(str) == name]
        lines.append(
            f"  {name:<22} {count:>5} ({count / len(primitives):5.1%}); length median {np.median(own):.0f}, "
            f"90th percentile {np.percentile(own, 90):.0f} steps"
        )
    return lines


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
