"""Checkpoints are checked before anything in them is instantiated (plato-inspect and our entry points).

LeRobot's processor loader instantiates any class a checkpoint's ``policy_preprocessor.json`` names:
a step ``{"class": "subprocess.Popen", "config": {"args": ["touch", "PWNED"]}}`` ran when
``plato-diagnose`` loaded the checkpoint.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from plato_lerobot.policies.common.checkpoint_check import (
    UnsafeCheckpointError,
    inspect_checkpoint,
    require_safe_checkpoint,
)

BIN = Path(sys.executable).parent


@pytest.fixture(scope="module")
def checkpoints(block2d_play, tmp_path_factory) -> dict[str, Path]:
    """A 2-step PLATO checkpoint trained by lerobot-train on the session's Block2D play, and a gc_act one
    built by LeRobot's factory and saved as lerobot-train saves it (its goal step included)."""
    from lerobot.configs import PreTrainedConfig
    from lerobot.datasets import LeRobotDatasetMetadata
    from lerobot.policies.factory import make_policy, make_pre_post_processors

    import lerobot_policy_plato  # noqa: F401  (registers the policy types)

    out = tmp_path_factory.mktemp("checkpoints")
    done = subprocess.run(
        [
            str(BIN / "lerobot-train"),
            "--policy.type=plato",
            "--dataset.repo_id=local/segmented",
            f"--dataset.root={block2d_play['segmented']}",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--batch_size=4",
            "--steps=2",
            "--save_freq=2",
            "--num_workers=0",
            f"--output_dir={out / 'plato'}",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    meta = LeRobotDatasetMetadata("local/segmented", root=block2d_play["segmented"])
    config = PreTrainedConfig.get_choice_class("gc_act")(device="cpu", push_to_hub=False)
    policy = make_policy(config, ds_meta=meta)
    pre, post = make_pre_post_processors(policy.config, dataset_stats=meta.stats)
    for part in (policy, pre, post):
        part.save_pretrained(out / "gc_act")
    return {"plato": out / "plato" / "checkpoints" / "last" / "pretrained_model", "gc_act": out / "gc_act"}


def copy_of(checkpoint: Path, tmp_path: Path) -> Path:
    target = tmp_path / "checkpoint"
    shutil.copytree(checkpoint, target)
    return target


@pytest.mark.parametrize("policy_type", ["plato", "gc_act"])
def test_a_trained_checkpoint_is_safe_and_its_world_is_named(checkpoints, policy_type):
    report = inspect_checkpoint(checkpoints[policy_type], world="block2d")
    assert report.ok, report.problems
    assert report.policy_type == policy_type and report.world == "block2d"
    assert "model.safetensors" in report.tensors and any("normalizer_processor" in s for s in report.steps)
    if policy_type == "gc_act":  # our own registered step is accepted
        assert any("plato_append_goal_to_environment_state" in s for s in report.steps), report.steps
    wrong = inspect_checkpoint(checkpoints[policy_type], world="block3d_flat")
    assert wrong.problems == [
        "trained on block2d play, not on block3d_flat play: evaluate it with --env.type=plato_block2d"
    ]


def test_a_processor_step_that_names_any_class_is_refused_before_it_runs(checkpoints, tmp_path):
    checkpoint = copy_of(checkpoints["plato"], tmp_path)
    pipeline = json.loads((checkpoint / "policy_preprocessor.json").read_text())
    marker = tmp_path / "PWNED"
    pipeline["steps"].append({"class": "subprocess.Popen", "config": {"args": ["touch", str(marker)]}})
    (checkpoint / "policy_preprocessor.json").write_text(json.dumps(pipeline))
    with pytest.raises(UnsafeCheckpointError, match="would import and run 'subprocess.Popen'"):
        require_safe_checkpoint(checkpoint)
    for command in (
        [str(BIN / "plato-inspect"), str(checkpoint)],
        [str(BIN / "plato-diagnose"), f"--checkpoint={checkpoint}", "--episodes=1", "--tasks=push_left"],
    ):
        done = subprocess.run(command, capture_output=True, text=True, timeout=300)
        assert done.returncode != 0 and "subprocess.Popen" in done.stdout + done.stderr, command
    assert not marker.exists(), "the checkpoint's code ran"


def test_damaged_files_are_named_with_the_fix(checkpoints, tmp_path):
    checkpoint = copy_of(checkpoints["plato"], tmp_path)
    model = checkpoint / "model.safetensors"
    model.write_bytes(model.read_bytes()[:-100])
    (checkpoint / "config.json").write_text((checkpoint / "config.json").read_text()[:50])
    (checkpoint / "policy_postprocessor.json").write_text(json.dumps({"steps": [{"registry_name": "no_such_step"}]}))
    problems = inspect_checkpoint(checkpoint).problems
    assert any("model.safetensors has" in p and "truncated download" in p for p in problems), problems
    assert any(p.startswith("config.json is not JSON") for p in problems), problems
    assert any("'no_such_step', which no installed" in p for p in problems), problems
    done = subprocess.run([str(BIN / "plato-inspect"), str(checkpoint)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 1 and "do not load it: 3 problem(s)" in done.stdout


@pytest.mark.slow  # ~15 s: two plato-diagnose start-ups
def test_plato_diagnose_names_another_worlds_checkpoint_or_dataset(checkpoints, block2d_play, tmp_path):
    """Another world's checkpoint or dataset ended in a raw tensor-shape error."""
    from plato_lerobot.worlds.registry import WORLDS

    flat = WORLDS["block3d_flat"]
    checkpoint = copy_of(checkpoints["plato"], tmp_path)
    config = json.loads((checkpoint / "config.json").read_text())
    config.update(robot_names=list(flat.agent_pos_names), object_names=list(flat.environment_state_names))
    (checkpoint / "config.json").write_text(json.dumps(config))
    dataset = tmp_path / "flat_play"  # the metadata of Block3D-Flat play is all the check reads
    shutil.copytree(block2d_play["segmented"] / "meta", dataset / "meta")
    info = json.loads((dataset / "meta" / "info.json").read_text())
    info["features"]["observation.state"]["names"] = list(flat.agent_pos_names)
    (dataset / "meta" / "info.json").write_text(json.dumps(info))
    diagnose = [str(BIN / "plato-diagnose"), "--episodes=1", "--tasks=push_left"]
    for args, message in (
        ([f"--checkpoint={checkpoint}", "--world=block2d"], "trained on block3d_flat play, not on block2d play"),
        ([f"--checkpoint={checkpoint}"], "share: pass --world block3d_flat or --world block3d_platforms"),
        ([f"--checkpoint={checkpoints['plato']}", f"--dataset={dataset}"], "is not Block2D play"),
    ):
        done = subprocess.run([*diagnose, *args], capture_output=True, text=True, timeout=300)
        assert done.returncode == 2 and message in done.stderr, done.stderr[-2000:]
