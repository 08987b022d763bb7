"""Bad numbers never train. NaN or inf: plato-segment and every method's training data reader name the
frame, and a loss that turns non-finite stops training before a NaN checkpoint is written. A rate
other than the world's: plato-segment refuses it. A training run that would evaluate in another world
than its dataset's: refused when training starts.

Before these checks a NaN written into ``observation.environment_state`` went through plato-segment
without a word, Play-GCBC trained on it to ``loss:nan`` and saved 190,467 NaN parameters with exit 0.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch
from lerobot.configs import PreTrainedConfig
from lerobot.datasets import LeRobotDatasetMetadata
from lerobot.policies.factory import make_policy

import lerobot_policy_plato  # noqa: F401  (registers the policy types)
from plato_lerobot import features as F
from plato_lerobot.datasets.integrity import NonFiniteDataError
from plato_lerobot.policies.common.finite import NonFiniteLossError
from plato_lerobot.scripts import plato_record, plato_segment

from helpers import REPO

DATA_FILE = "data/chunk-000/file-000.parquet"
BIN = Path(sys.executable).parent
BAD_EPISODE, BAD_FRAME = 1, 7


@pytest.fixture(scope="module")
def play(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("non_finite")
    plato_record.main(
        [
            "--world",
            "block2d",
            "--episodes",
            "2",
            "--max-episode-steps",
            "60",
            "--repo-id",
            "local/raw",
            "--seed",
            "0",
            "--root",
            str(root / "raw"),
        ]
    )
    plato_segment.main(
        ["--input", str(root / "raw"), "--input-repo-id", "local/raw", "--output", str(root / "segmented")]
    )
    return {"raw": root / "raw", "segmented": root / "segmented"}


def poisoned_copy(source: Path, target: Path, key: str, value: float = float("nan")) -> Path:
    """``source`` copied to ``target`` with one entry of ``key`` at (BAD_EPISODE, BAD_FRAME) set to ``value``."""
    shutil.copytree(source, target)
    path = target / DATA_FILE
    table = pq.read_table(path)
    rows = np.flatnonzero(
        (table.column("episode_index").to_numpy() == BAD_EPISODE)
        & (table.column("frame_index").to_numpy() == BAD_FRAME)
    )
    column = table.column(key).combine_chunks()
    values = column.flatten().to_numpy().reshape(len(column), -1).copy()
    values[rows[0], 0] = value
    replaced = pa.FixedSizeListArray.from_arrays(
        pa.array(values.reshape(-1), type=column.type.value_type), column.type.list_size
    )
    pq.write_table(table.set_column(table.schema.get_field_index(key), key, replaced), path)
    return target


def test_plato_segment_names_the_column_episode_and_frame(play, tmp_path, capsys):
    raw = poisoned_copy(play["raw"], tmp_path / "raw", F.OBS_ENV_STATE)
    with pytest.raises(SystemExit) as exit_:
        plato_segment.main(["--input", str(raw), "--input-repo-id", "local/raw", "--output", str(tmp_path / "out")])
    assert exit_.value.code == 2
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert line.startswith("plato-segment: error:") and f"'{F.OBS_ENV_STATE}'" in line
    assert f"episode {BAD_EPISODE} at frame {BAD_FRAME}" in line and "delete_episodes" in line
    assert not (tmp_path / "out").exists(), "nothing written"


def test_plato_segment_replaces_stats_an_edit_made_stale_and_keeps_the_rest(play, tmp_path, caplog):
    """A finite value fixed in a data file after recording: the input's action stats are stale.
    The output's are computed from the data; the untouched columns keep the recorder's, bit for bit."""
    raw = poisoned_copy(play["raw"], tmp_path / "raw", F.ACTION, value=1e4)
    with caplog.at_level("WARNING"):
        plato_segment.main(["--input", str(raw), "--input-repo-id", "local/raw", "--output", str(tmp_path / "out")])
    assert f"statistics of {F.ACTION} do not match its data" in caplog.text
    before = json.loads((raw / "meta" / "stats.json").read_text())
    after = json.loads((tmp_path / "out" / "meta" / "stats.json").read_text())
    assert before[F.ACTION]["max"][0] < 1e4 and after[F.ACTION]["max"][0] == pytest.approx(1e4)
    assert all(after[key] == before[key] for key in before if key != F.ACTION)
    episodes = pq.read_table(next((tmp_path / "out" / "meta" / "episodes").glob("*/*.parquet")))
    assert max(episodes.column(f"stats/{F.ACTION}/max").to_pylist()[BAD_EPISODE]) == pytest.approx(1e4)


@pytest.mark.parametrize("method", ["plato", "play_gcbc", "gc_act"])
@pytest.mark.parametrize("key, value", [(F.OBS_STATE, float("nan")), (F.ACTION, float("inf"))])
def test_every_method_refuses_non_finite_training_data(play, tmp_path, method, key, value):
    """What lerobot-train's make_policy does with the dataset: the training-data reader checks the frames."""
    segmented = poisoned_copy(play["segmented"], tmp_path / "segmented", key, value)
    meta = LeRobotDatasetMetadata("local/segmented", root=segmented)
    config = PreTrainedConfig.get_choice_class(method)(device="cpu", push_to_hub=False)
    with pytest.raises(
        NonFiniteDataError,
        match=rf"'{key}' holds NaN or inf in 1 frame\(s\), the first in episode "
        rf"{BAD_EPISODE} at frame {BAD_FRAME}",
    ):
        make_policy(config, ds_meta=meta)


def test_a_non_finite_loss_stops_training_before_the_step(play):
    meta = LeRobotDatasetMetadata("local/segmented", root=play["segmented"])
    config = PreTrainedConfig.get_choice_class("play_gcbc")(device="cpu", push_to_hub=False)
    policy = make_policy(config, ds_meta=meta)
    batch = {"index": torch.arange(4)}
    loss, _ = policy.forward(batch)
    assert torch.isfinite(loss)
    with torch.no_grad():
        next(policy.parameters()).fill_(float("nan"))  # a diverged run
    with pytest.raises(NonFiniteLossError, match="no NaN checkpoint is written.*optimizer_lr"):
        policy.forward(batch)


def test_plato_segment_refuses_another_rate_than_the_worlds(play, tmp_path, capsys):
    """info.json with fps 30 over 10 Hz Block2D play was carried through silently."""
    raw = tmp_path / "raw"
    shutil.copytree(play["raw"], raw)
    info = json.loads((raw / "meta" / "info.json").read_text())
    (raw / "meta" / "info.json").write_text(json.dumps({**info, "fps": 30}))
    with pytest.raises(SystemExit):
        plato_segment.main(["--input", str(raw), "--input-repo-id", "local/raw", "--output", str(tmp_path / "out")])
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert "says fps 30, but block2d play is recorded at 10 Hz" in line and not (tmp_path / "out").exists()


def test_training_refuses_an_eval_world_other_than_the_datasets(play, tmp_path):
    from plato_lerobot.policies.common.world_layout import WorldLayoutError, check_training_env

    meta = LeRobotDatasetMetadata("local/segmented", root=play["segmented"])
    check_training_env(meta, [f"--config_path={REPO / 'configs' / 'block2d' / 'plato.json'}"])  # its env: block2d
    check_training_env(meta, [])  # no evaluation during training
    config = tmp_path / "config.json"  # another world's config with an in-training evaluation
    config.write_text(
        json.dumps(
            {
                **json.loads((REPO / "configs" / "block2d" / "plato.json").read_text()),
                "env": {"type": "plato_block3d_flat", "task": "push_left"},
            }
        )
    )
    for argv in ([f"--config_path={config}"], ["--env.type=plato_block3d_flat"]):
        with pytest.raises(
            WorldLayoutError,
            match="would evaluate in plato_block3d_flat .* is block2d play.*"
            r"--env.type=plato_block2d \(configs/block2d/<method>.json\)",
        ):
            check_training_env(meta, argv)


@pytest.mark.slow  # ~12 s: a lerobot-train start-up (the check itself is tested above, in-process)
def test_lerobot_train_in_another_worlds_env_stops_before_the_first_step(play, tmp_path):
    """3D play trained with configs/block2d/plato.json (env plato_block2d) trained to the end, then failed at the
    first evaluation; here Block2D play with a Block3D env, the same mismatch the other way round."""
    done = subprocess.run(
        [
            str(BIN / "lerobot-train"),
            "--policy.type=plato",
            "--env.type=plato_block3d_flat",
            "--env.task=push_left",
            "--dataset.repo_id=local/segmented",
            f"--dataset.root={play['segmented']}",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--steps=2",
            "--batch_size=2",
            "--num_workers=0",
            f"--output_dir={tmp_path / 'train'}",
            "--wandb.enable=false",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode != 0 and "WorldLayoutError" in done.stderr, done.stderr[-3000:]
    assert "--env.type=plato_block2d" in done.stderr and not (tmp_path / "train" / "checkpoints").exists()
