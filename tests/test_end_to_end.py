"""The whole pipeline at tiny scale, through the commands a user runs:
plato-record -> plato-segment -> lerobot-train --policy.type=plato -> lerobot-eval --env.type=plato_block2d.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.pyplot as plt

from plato_lerobot.benchmark.pictures import first_episode_outcomes, rollout_strip

from helpers import run


def assert_at_most_one_line_about_torchcodec(printed: str) -> None:
    """Without system FFmpeg, LeRobot logged ~100 traceback lines per dataset; the plugin keeps one line."""
    assert "libtorchcodec" not in printed, printed[-3000:]
    assert sum("torchcodec" in line for line in printed.splitlines()) <= 1, printed[-3000:]


def test_record_segment_train_eval(tmp_path):
    raw, segmented = tmp_path / "play", tmp_path / "play_segmented"
    run(
        [
            "plato-record",
            "--world",
            "block2d",
            "--episodes",
            "4",
            "--root",
            str(raw),
            "--repo-id",
            "local/play",
            "--seed",
            "0",
        ]
    )
    run(["plato-segment", "--input", str(raw), "--input-repo-id", "local/play", "--output", str(segmented)])
    trained = run(
        [
            "lerobot-train",
            "--policy.type=plato",
            "--dataset.repo_id=local/play_segmented",
            f"--dataset.root={segmented}",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--batch_size=4",
            "--steps=4",
            "--save_freq=4",
            "--log_freq=2",
            "--num_workers=0",
            f"--output_dir={tmp_path / 'train'}",
        ]
    )
    checkpoint = tmp_path / "train" / "checkpoints" / "last" / "pretrained_model"
    assert (checkpoint / "model.safetensors").exists() and (checkpoint / "config.json").exists()
    evaluated = run(
        [
            "lerobot-eval",
            f"--policy.path={checkpoint}",
            "--env.type=plato_block2d",
            "--env.task=push_left",
            "--eval.n_episodes=2",
            "--eval.batch_size=2",
            "--policy.device=cpu",
            f"--output_dir={tmp_path / 'eval'}",
        ]
    )
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 2 and 0.0 <= info["overall"]["pc_success"] <= 100.0
    assert len(info["per_task"][0]["metrics"]["successes"]) == 2
    assert all(Path(p).exists() for p in info["overall"]["video_paths"])
    strip = rollout_strip(
        tmp_path / "eval", ["push_left", "tip"], ["Push-L", "Tip"], tmp_path / "rollouts.png", frames=4
    )
    first = "✓" if info["per_task"][0]["metrics"]["successes"][0] else "✗"
    assert strip == tmp_path / "rollouts.png" and plt.imread(strip).shape[:2] == (135, 504), "one row: push_left"
    assert first_episode_outcomes(info)["push_left"][0] == (first == "✓")
    for printed in (trained, evaluated):
        assert_at_most_one_line_about_torchcodec(printed)
