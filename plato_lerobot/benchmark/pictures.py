"""What a policy does, as a picture: a strip of frames per task, cut from ``lerobot-eval``'s rollout videos.

Each row is one task's first rendered evaluation episode, from its start to its end in evenly
spaced frames, labelled with the task, whether that episode succeeded and the task's success rate
over the whole evaluation. The benchmark draws it for PLATO's first seed (``rollouts_plato.png``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def video_frames(path: Path, count: int) -> list[np.ndarray]:
    """``count`` evenly spaced RGB frames of an mp4, first and last included (PyAV, which LeRobot installs)."""
    import av

    with av.open(str(path)) as container:
        frames = [frame.to_ndarray(format="rgb24") for frame in container.decode(video=0)]
    if not frames:
        return []
    picks = np.linspace(0, len(frames) - 1, min(count, len(frames))).round().astype(int)
    return [frames[i] for i in picks]


def first_episode_outcomes(eval_info: dict) -> dict[str, tuple[bool | None, float | None, int | None]]:
    """Per task: whether its first episode (the first one rendered) succeeded, its success rate and episodes."""
    outcomes = {}
    for task, group in eval_info.get("per_group", {}).items():
        entries = [e for e in eval_info.get("per_task", []) if e.get("task_group") == task]
        first = entries[0]["metrics"]["successes"] if entries and "metrics" in entries[0] else None
        rate = group.get("pc_success")
        outcomes[task] = (
            bool(first[0]) if first else None,
            None if rate is None else float(rate),
            group.get("n_episodes"),
        )
    return outcomes


def rollout_strip(eval_dir: Path, tasks: list[str], titles: list[str], path: Path, frames: int = 6) -> Path | None:
    """The strip of ``eval_dir`` (a ``lerobot-eval`` output folder with videos) written to ``path``; None without videos."""
    eval_dir = Path(eval_dir)
    videos = {task: sorted((eval_dir / "videos").glob(f"{task}_*/eval_episode_0.mp4")) for task in tasks}
    rows = [(task, title, videos[task][0]) for task, title in zip(tasks, titles, strict=True) if videos[task]]
    if not rows:
        return None
    info_path = eval_dir / "eval_info.json"
    outcomes = first_episode_outcomes(json.loads(info_path.read_text())) if info_path.exists() else {}

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(rows), frames, figsize=(1.4 * frames, 1.5 * len(rows)), squeeze=False)
    for row, (task, title, video) in enumerate(rows):
        images = video_frames(video, frames)
        succeeded, rate, episodes = outcomes.get(task, (None, None, None))
        label = title + ("" if succeeded is None else " ✓" if succeeded else " ✗")
        label += "" if rate is None else f"\n{rate:.0f} % of {episodes or '?'} episodes"
        for column, ax in enumerate(axes[row]):
            ax.set_xticks([])
            ax.set_yticks([])
            if column < len(images):
                ax.imshow(images[column])
            else:
                ax.axis("off")
        axes[row][0].set_ylabel(label, rotation=0, ha="right", va="center", fontsize=8)
    axes[0][0].set_title("start", fontsize=8)
    axes[0][-1].set_title("end", fontsize=8)
    fig.tight_layout(pad=0.3)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
