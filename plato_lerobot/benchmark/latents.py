"""The paper's latent figure: t-SNE of posterior latents of held-out interactions, coloured by
the scripted primitive being executed, PLATO next to Play-LMP.

Each held-out interaction gives one window: PLATO's tau^(i) (H frames from ``max(c_s - S, start)``,
the start of its soft boundary, clipped to the episode). Both models' posteriors encode the same
window (states only, normalised with the checkpoint's own statistics), and the posterior mean is
embedded with a small exact t-SNE (numpy; no scikit-learn needed). Beside the picture,
``latents_tsne.json`` gives each primitive's 5-NN recall in z space: how well the posterior tells it
from the others, as a number.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import torch

from plato_lerobot.benchmark.presets import METHOD_NAMES

# --- exact t-SNE (van der Maaten & Hinton 2008), O(n^2), for a few hundred points ----------


def _conditional_p(distances: np.ndarray, perplexity: float, tol: float = 1e-5, iters: int = 60) -> np.ndarray:
    n = len(distances)
    p = np.zeros((n, n))
    target = np.log(perplexity)
    for i in range(n):
        d = np.delete(distances[i], i)
        lo, hi, beta = 0.0, np.inf, 1.0
        for _ in range(iters):
            w = np.exp(-(d - d.min()) * beta)
            s = w.sum()
            h = np.log(s) + beta * np.sum((d - d.min()) * w) / s
            if abs(h - target) < tol:
                break
            if h > target:
                lo, beta = beta, beta * 2 if hi == np.inf else (beta + hi) / 2
            else:
                hi, beta = beta, (beta + lo) / 2
        p[i, np.arange(n) != i] = w / s
    return p


def tsne(x: np.ndarray, perplexity: float = 30.0, iterations: int = 750, seed: int = 0) -> np.ndarray:
    """(n, d) -> (n, 2) exact t-SNE with early exaggeration and momentum (gains as in the paper)."""
    x = np.asarray(x, dtype=np.float64)
    n = len(x)
    if n < 4:
        return np.pad(x[:, :2], ((0, 0), (0, max(0, 2 - x.shape[1]))))
    x = (x - x.mean(0)) / (x.std(0) + 1e-8)
    distances = np.square(x[:, None] - x[None]).sum(-1)
    p = _conditional_p(distances, min(perplexity, (n - 1) / 3))
    p = (p + p.T) / (2 * n)
    p = np.maximum(p, 1e-12)
    rng = np.random.default_rng(seed)
    y = rng.normal(0, 1e-4, (n, 2))
    velocity, gains = np.zeros_like(y), np.ones_like(y)
    for it in range(iterations):
        exaggeration = 12.0 if it < 250 else 1.0
        momentum = 0.5 if it < 250 else 0.8
        diff = y[:, None] - y[None]
        num = 1.0 / (1.0 + np.square(diff).sum(-1))
        np.fill_diagonal(num, 0.0)
        q = np.maximum(num / num.sum(), 1e-12)
        grad = 4.0 * (((exaggeration * p - q) * num)[:, :, None] * diff).sum(1)
        gains = np.where(np.sign(grad) != np.sign(velocity), gains + 0.2, gains * 0.8).clip(0.01)
        velocity = momentum * velocity - 200.0 * gains * grad
        y = y + velocity
        y -= y.mean(0)
    return y


def primitive_recall(z: np.ndarray, labels: np.ndarray, k: int = 5) -> dict[str, float]:
    """Per primitive, the share of its interactions whose k nearest other latents vote for it.

    The number behind the t-SNE picture: a primitive the posterior sets apart scores near 1, one whose
    latents lie among another primitive's near 0. Distances are taken in the standardised z space the
    t-SNE embeds (leave-one-out, ties to the lower label), so no 2-D projection flatters a cluster.
    """
    x = np.asarray(z, dtype=np.float64)
    x = (x - x.mean(0)) / (x.std(0) + 1e-8)
    distances = np.square(x[:, None] - x[None]).sum(-1)
    np.fill_diagonal(distances, np.inf)
    kinds, codes = np.unique(labels, return_inverse=True)
    neighbours = codes[np.argsort(distances, axis=1)[:, : min(k, len(x) - 1)]]
    votes = np.stack([(neighbours == c).sum(1) for c in range(len(kinds))], axis=1)
    hit = votes.argmax(1) == codes
    return {str(kind): float(hit[codes == c].mean()) for c, kind in enumerate(kinds)}


def recall_table(labels: np.ndarray, recall: dict[str, dict[str, float]]) -> dict:
    """What ``latents_tsne.json`` holds: interactions per primitive and each method's recall."""
    kinds, counts = np.unique(labels, return_counts=True)
    return {"interactions": {str(k): int(c) for k, c in zip(kinds, counts, strict=True)}, "knn5_recall": recall}


# --- held-out interaction windows and posterior latents -------------------------------------


def heldout_windows(root: Path, horizon: int, soft_boundary: int, max_points: int, seed: int = 0):
    """(window (K, H) global frame indices, primitive label per window) of a segmented dataset."""
    from plato_lerobot.policies.common.sampler import PlayFrames, clipped_window, interaction_table

    root = Path(root)
    info = json.loads((root / "meta" / "info.json").read_text())
    frames = PlayFrames.from_root(root, info["features"])
    table = interaction_table(frames)
    first = np.maximum(table["cs"] - soft_boundary, table["start"])
    window = clipped_window(first, horizon, table["length"] - 1) + table["base"][:, None]
    labels = primitive_labels(root)[table["base"] + table["cs"]]
    if len(window) > max_points:
        keep = np.sort(np.random.default_rng(seed).choice(len(window), max_points, replace=False))
        window, labels = window[keep], labels[keep]
    return frames, window, labels


def primitive_labels(root: Path) -> np.ndarray:
    """The LeRobot task string (the scripted primitive) of every frame, in global index order."""
    files = sorted(Path(root).glob("data/*/*.parquet"))
    table = pa.concat_tables(pq.read_table(f, columns=["index", "task_index"]) for f in files).sort_by("index")
    tasks = pq.read_table(Path(root) / "meta" / "tasks.parquet").to_pandas()
    names = {int(i): str(name) for name, i in zip(tasks.index, tasks["task_index"], strict=True)}
    return np.array([names.get(int(i), "?") for i in table.column("task_index").to_numpy()])


def posterior_latents(checkpoint: Path, frames, window: np.ndarray) -> np.ndarray:
    """Posterior means (K, |z|) of a checkpoint for the given windows, with its own normalisation."""
    from lerobot.policies.factory import get_policy_class, make_pre_post_processors
    from lerobot.processor import NormalizerProcessorStep

    from plato_lerobot.policies.common.batching import NormalisedFrames
    from plato_lerobot.policies.common.checkpoint_check import require_safe_checkpoint

    require_safe_checkpoint(checkpoint)  # before LeRobot instantiates the processor steps it names
    config = json.loads((Path(checkpoint) / "config.json").read_text())
    policy = get_policy_class(config["type"]).from_pretrained(str(checkpoint))
    policy.eval()
    pre, _ = make_pre_post_processors(policy.config, pretrained_path=str(checkpoint))
    stats = next(step.stats for step in pre.steps if isinstance(step, NormalizerProcessorStep))
    normalised = NormalisedFrames(frames, policy.config, stats)
    with torch.no_grad():
        windows = normalised.windows(window, window[:, -1])
        return policy.posterior(windows.states).mean.cpu().numpy()


def latent_figure(
    checkpoints: dict[str, Path],
    heldout_root: Path,
    path: Path,
    max_points: int = 300,
    horizon: int = 20,
    soft_boundary: int = 10,
    which: str = "held-out",
) -> Path | None:
    """One t-SNE panel per method (PLATO, Play-LMP), points coloured by primitive."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not checkpoints:
        return None
    frames, window, labels = heldout_windows(heldout_root, horizon, soft_boundary, max_points)
    if len(window) < 4:
        return None
    kinds = sorted(set(labels))
    colours = plt.get_cmap("tab10")
    fig, axes = plt.subplots(1, len(checkpoints), figsize=(4.2 * len(checkpoints), 4.2), squeeze=False)
    embeddings, recall = {}, {}
    for ax, (method, checkpoint) in zip(axes[0], checkpoints.items(), strict=True):
        z = posterior_latents(checkpoint, frames, window)
        y = tsne(z)
        embeddings[method], recall[method] = y, primitive_recall(z, labels)
        for k, kind in enumerate(kinds):
            mask = labels == kind
            ax.scatter(y[mask, 0], y[mask, 1], s=8, color=colours(k % 10), label=kind)
        mean_recall = 100 * np.mean(list(recall[method].values()))
        ax.set_title(
            f"{METHOD_NAMES.get(method, method)}: posterior z of {which} interactions\n"
            f"5-NN recall of the primitive, mean over primitives {mean_recall:.0f} %",
            fontsize=9,
        )
        ax.set_xticks([])
        ax.set_yticks([])
    axes[0][-1].legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    np.savez(Path(path).with_suffix(".npz"), labels=labels, **dict(embeddings.items()))
    Path(path).with_suffix(".json").write_text(json.dumps(recall_table(labels, recall), indent=1))
    return Path(path)
