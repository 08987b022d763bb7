"""A damaged parquet file is named, with the fix, by plato-segment and by the play policies' data reader.

Without the footer check LeRobot's loader says ``DatasetGenerationError`` (the file only in an
earlier log line) and pyarrow, in the samplers, "Parquet magic bytes not found" (no file at all).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from lerobot.configs import PreTrainedConfig
from lerobot.datasets import LeRobotDatasetMetadata
from lerobot.policies.factory import make_policy

import lerobot_policy_plato  # noqa: F401  (registers the policy types)
from plato_lerobot.datasets.integrity import UnreadableDataError, unreadable_files
from plato_lerobot.policies.common.sampler import PlayFrames
from plato_lerobot.scripts import plato_record, plato_segment

DATA_FILE = "data/chunk-000/file-000.parquet"
EPISODES_FILE = "meta/episodes/chunk-000/file-000.parquet"
RECORD_ARGS = [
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
]


@pytest.fixture(scope="module")
def play(tmp_path_factory) -> dict[str, Path]:
    """A real two-episode Block2D recording and its segmented copy (both intact)."""
    root = tmp_path_factory.mktemp("unreadable")
    plato_record.main([*RECORD_ARGS, "--root", str(root / "raw")])
    plato_segment.main(
        ["--input", str(root / "raw"), "--input-repo-id", "local/raw", "--output", str(root / "segmented")]
    )
    return {"raw": root / "raw", "segmented": root / "segmented"}


def damaged_copy(source: Path, target: Path, name: str = DATA_FILE) -> Path:
    """``source`` copied to ``target`` with ``name`` cut to half its size (a kill or a short copy)."""
    shutil.copytree(source, target)
    path = target / name
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    return target


def segment_error(capsys, *args) -> str:
    """Run plato-segment in-process, expect its usage-error exit (2), return the error line."""
    with pytest.raises(SystemExit) as exit_:
        plato_segment.main([str(arg) for arg in args])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.startswith("plato-segment: error:")]
    assert len(lines) == 1, err
    return lines[0]


def test_intact_datasets_have_no_unreadable_file(play):
    assert unreadable_files(play["raw"]) == [] and unreadable_files(play["segmented"]) == []


@pytest.mark.parametrize("name", [DATA_FILE, EPISODES_FILE])
def test_plato_segment_names_a_truncated_file_and_the_fix(play, tmp_path, capsys, name):
    raw = damaged_copy(play["raw"], tmp_path / "raw", name)
    line = segment_error(capsys, "--input", raw, "--output", tmp_path / "out")
    assert name in line and "cannot be read" in line and "magic bytes" in line.lower(), line
    assert f"plato-record --resume --root {raw}" in line and "re-record" in line, line
    assert "DatasetGenerationError" not in line and not (tmp_path / "out").exists()


def test_the_command_exits_non_zero_with_one_line(play, tmp_path):
    raw = damaged_copy(play["raw"], tmp_path / "raw")
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "plato_lerobot.scripts.plato_segment",
            "--input",
            str(raw),
            "--output",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 2, done.stderr[-3000:]
    errors = [line for line in done.stderr.splitlines() if "error" in line.lower()]
    assert len(errors) == 1 and DATA_FILE in errors[0], done.stderr[-3000:]
    assert "Traceback" not in done.stderr and "DatasetGenerationError" not in done.stderr


def test_the_fix_it_names_works_for_a_killed_recording(play, tmp_path, capsys):
    """``plato-record --resume`` (the same command) repairs the tail; plato-segment then runs."""
    raw = damaged_copy(play["raw"], tmp_path / "raw")
    segment_error(capsys, "--input", raw, "--output", tmp_path / "out")
    plato_record.main([*RECORD_ARGS, "--root", str(raw), "--resume"])
    assert unreadable_files(raw) == []
    plato_segment.main(["--input", str(raw), "--output", str(tmp_path / "out")])
    assert LeRobotDatasetMetadata("local/raw_segmented", root=tmp_path / "out").total_episodes == 2


def test_play_frames_name_the_file_and_the_fix(play, tmp_path):
    segmented = damaged_copy(play["segmented"], tmp_path / "segmented")
    features = LeRobotDatasetMetadata("local/segmented", root=segmented).features  # meta/ is intact
    with pytest.raises(UnreadableDataError) as error:
        PlayFrames.from_root(segmented, features, "local/segmented")
    message = str(error.value)
    assert "\n" not in message and DATA_FILE in message and str(segmented) in message
    assert "plato-segment --overwrite" in message and "plato-record" in message


def test_policy_training_data_names_the_file(play, tmp_path):
    """What lerobot-train's make_policy does with the dataset's metadata: the policy reads the frames."""
    segmented = damaged_copy(play["segmented"], tmp_path / "segmented")
    meta = LeRobotDatasetMetadata("local/segmented", root=segmented)
    config = PreTrainedConfig.get_choice_class("plato")(device="cpu", push_to_hub=False)
    with pytest.raises(UnreadableDataError, match="data/chunk-000/file-000.parquet cannot be read"):
        make_policy(config, ds_meta=meta)


def test_lerobot_train_names_the_file_after_its_traceback(play, tmp_path):
    """LeRobot loads the dataset before our policy exists; the plugin's exit hook names the file and the fix."""
    segmented = damaged_copy(play["segmented"], tmp_path / "segmented")
    done = subprocess.run(
        [
            str(Path(sys.executable).parent / "lerobot-train"),
            "--policy.type=plato",
            "--dataset.repo_id=local/segmented",
            f"--dataset.root={segmented}",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--steps=1",
            "--batch_size=2",
            "--num_workers=0",
            f"--output_dir={tmp_path / 'train'}",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode != 0
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith("lerobot-train: dataset ") and f"{DATA_FILE} cannot be read" in last, done.stderr[-3000:]
    assert "plato-segment --overwrite" in last
