"""plato-benchmark: the smoke preset end to end through the real commands, the results
files and plots, resuming, and the example script / notebook on the trained PLATO checkpoint."""

from __future__ import annotations

import contextlib
import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

from plato_lerobot.benchmark.latents import primitive_recall, tsne
from plato_lerobot.benchmark.results import mean_se
from plato_lerobot.benchmark.runner import parse_eval_info

from helpers import BIN, REPO, run

TASKS = ["push_left", "push_right", "pull_left", "pull_right", "lift", "tip", "side_rotate"]
PNG = b"\x89PNG\r\n\x1a\n"


def benchmark_command() -> list[str]:
    script = BIN / "plato-benchmark"
    return [str(script)] if script.exists() else [sys.executable, "-m", "plato_lerobot.scripts.plato_benchmark"]


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "smoke"
    stdout = run([*benchmark_command(), "--world", "block2d", "--preset", "smoke", "--output", str(out), "--jobs", "2"])
    return out, stdout


def test_smoke_preset_end_to_end(smoke):
    out, stdout = smoke
    assert "| PLATO (ours) |" in stdout and "| PLATO (paper) |" in stdout
    results = json.loads((out / "results.json").read_text())
    assert results["tasks"] == TASKS
    assert [row["method"] for row in results["methods"]] == ["plato", "play_lmp", "play_gcbc"]
    assert results["copy_baseline_l1"] > 0  # the copy-the-previous-action floor, from the play data
    for row in results["methods"]:
        assert row["samples_per_s_mean"] > 0 and row["train_s_mean"] > 0
        assert row["final_l1_mean"] > 0 and 0.0 < row["data_fraction_mean"] < 1.0
        diagnosed = row["diagnose"]  # plato-diagnose ran on every run: 1 episode per task in smoke
        assert diagnosed["seeds"] == [0] and 0.0 <= diagnosed["prior_success"] <= 100.0
        assert diagnosed["demo_speed"] > 10.0 and diagnosed["robot_speed"] >= 0.0 and diagnosed["unit"] == "px"
        assert (diagnosed["posterior_success"] is None) == (row["method"] == "play_gcbc")  # GCBC has no latent
        for task in TASKS:
            cell = row["tasks"][task]
            assert cell["n_episodes"] == 2 and 0.0 <= cell["mean"] <= 100.0
            assert cell["paper_mean"] is not None
    with open(out / "results.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 3 * len(TASKS)
    assert {r["method"] for r in rows} == {"plato", "play_lmp", "play_gcbc"}
    markdown = (out / "results.md").read_text()
    assert "Push-L" in markdown and "Copy baseline" in markdown and "Settings beyond the defaults" in markdown
    assert "segmented at contact" in markdown and results["preset"]["segmentation"] == "contact"
    assert "success, posterior z (%)" in markdown and "LeRobot data share" in markdown
    for name in ("success_bars.png", "latents_tsne.png", "rollouts_plato.png"):
        assert (out / name).read_bytes()[:8] == PNG, name
    embedding = np.load(out / "latents_tsne.npz")
    assert embedding["plato"].shape == (len(embedding["labels"]), 2)
    separability = json.loads((out / "latents_tsne.json").read_text())
    assert set(separability["knn5_recall"]) == {"plato", "play_lmp"}
    assert sum(separability["interactions"].values()) == len(embedding["labels"])
    assert all(0.0 <= r <= 1.0 for r in separability["knn5_recall"]["plato"].values())
    info = json.loads((out / "runs" / "plato" / "seed0" / "eval" / "eval_info.json").read_text())
    assert info["per_task"], "lerobot-eval wrote no episodes"
    # PLATO's test-time periods (configs/block2d/plato.json) reach its evaluation, diagnosis and row
    for log in ("eval_plato_seed0", "diagnose_plato_seed0"):
        assert "--policy.flush_horizon=10" in (out / "logs" / f"{log}.log").read_text().splitlines()[0], log
    plato_row = next(row for row in results["methods"] if row["method"] == "plato")
    assert plato_row["policy_flags"][-2:] == ["--policy.replan_horizon=20", "--policy.flush_horizon=10"]
    for method in ("plato", "play_lmp", "play_gcbc"):
        assert (out / "runs" / method / "seed0" / "train.done.json").exists()
        assert (out / "runs" / method / "seed0" / "eval.done.json").exists()
        assert (out / "runs" / method / "seed0" / "diagnose.json").exists()


def test_rerun_keeps_finished_runs(smoke):
    out, _ = smoke
    before = (out / "runs" / "plato" / "seed0" / "train.done.json").read_text()
    stdout = run([*benchmark_command(), "--world", "block2d", "--preset", "smoke", "--output", str(out), "--no-tsne"])
    assert stdout.count("done before") == 9  # 3 trainings, 3 evaluations and 3 diagnoses kept
    assert (out / "runs" / "plato" / "seed0" / "train.done.json").read_text() == before


def test_no_diagnosis_keeps_the_runs_and_tables_them_without_it(smoke, capsys):
    """``--diagnose-episodes 0`` (a slow world's table first): the finished runs are kept, their diagnoses
    neither rerun nor refused, and the table has no diagnosis."""
    from plato_lerobot.scripts import plato_benchmark as cli

    out, _ = smoke
    (out / "results.json").rename(out / "results_diagnosed.json")
    try:
        cli.main(
            ["--world", "block2d", "--preset", "smoke", "--output", str(out), "--no-tsne", "--diagnose-episodes", "0"]
        )
        assert capsys.readouterr().out.count("done before") == 6  # 3 trainings and 3 evaluations
        results = json.loads((out / "results.json").read_text())
        assert results["preset"]["diagnose_episodes"] == 0 and all(
            row["diagnose"] is None for row in results["methods"]
        )
    finally:
        (out / "results_diagnosed.json").replace(out / "results.json")
    with pytest.raises(SystemExit) as exit_:
        cli.main(["--output", str(out), "--diagnose-episodes", "-1"])
    assert exit_.value.code == 2 and "argument --diagnose-episodes: must be 0 or more" in capsys.readouterr().err


@pytest.mark.slow  # ~35 s: a retraining and its evaluation (benchmarks/ablation.py)
def test_ablation_retrains_with_the_flags_and_tables_both(smoke):
    """benchmarks/ablation.py: the benchmark's PLATO run against PLATO retrained with input_clip, same seed."""
    out, _ = smoke
    script = str(REPO / "benchmarks" / "ablation.py")
    stdout = run(
        [
            sys.executable,
            script,
            str(out),
            "--method",
            "plato",
            "--name",
            "clip3",
            "--flags=--policy.input_clip=3",
            "--flags=--policy.changepoint_weight=20",
        ]
    )
    report = json.loads((out / "ablation_clip3.json").read_text())
    assert [(r["variant"], r["seed"]) for r in report["rows"]] == [("benchmark", 0), ("clip3", 0)]
    assert all(r["n_episodes"] == 2 * len(TASKS) and r["max_kl"] is not None for r in report["rows"])
    config = json.loads(
        (
            out
            / "runs"
            / "plato+clip3"
            / "seed0"
            / "train"
            / "checkpoints"
            / "last"
            / "pretrained_model"
            / "config.json"
        ).read_text()
    )
    assert config["input_clip"] == 3.0 and config["changepoint_weight"] == 20.0  # both flags, repeated --flags
    assert "| clip3 | 0 |" in stdout and (out / "ablation_clip3.md").exists()
    refused = subprocess.run(
        [sys.executable, script, str(out), "--name", "x", "--flags=--steps=5"], capture_output=True, text=True, cwd=REPO
    )
    assert refused.returncode != 0 and "only --policy.* flags" in refused.stderr


def test_test_time_ablation_evaluates_the_benchmarks_checkpoint_again_with_the_flag(smoke):
    """benchmarks/ablation.py --test-time: no retraining; the benchmark's PLATO checkpoint is evaluated again
    with --policy.flush_horizon, and both rows come from that one checkpoint."""
    out, _ = smoke
    script = str(REPO / "benchmarks" / "ablation.py")
    flag = "--policy.flush_horizon=1000"
    stdout = run(
        [sys.executable, script, str(out), "--method", "plato", "--name", "memory", "--test-time", f"--flags={flag}"]
    )
    report = json.loads((out / "ablation_memory.json").read_text())
    assert report["test_time"] and [(r["variant"], r["seed"]) for r in report["rows"]] == [
        ("benchmark", 0),
        ("memory", 0),
    ]
    assert all(r["n_episodes"] == 2 * len(TASKS) for r in report["rows"])
    assert not (out / "runs" / "plato+memory").exists()  # nothing retrained
    again = json.loads((out / "runs" / "plato" / "seed0" / "eval+memory.done.json").read_text())
    assert again["settings"]["eval_flags"] == [flag]
    command = (out / "logs" / "eval+memory_plato_seed0.log").read_text().splitlines()[0].split()
    assert flag in command and "--policy.flush_horizon=10" not in command  # it overrides the config's period
    assert "evaluated again with `--policy.flush_horizon=1000`" in stdout
    again = run(
        [sys.executable, script, str(out), "--method", "plato", "--name", "memory", "--test-time", f"--flags={flag}"]
    )
    assert "eval plato/seed0 (eval+memory): done before, kept" in again  # a rerun keeps both evaluations
    for flags, refusal in (
        (["--test-time", "--flags=--policy.input_clip=3"], "change what a policy learns"),
        (["--flags=--policy.flush_horizon=5"], "add --test-time"),
    ):
        refused = subprocess.run(
            [sys.executable, script, str(out), "--name", "x", *flags], capture_output=True, text=True, cwd=REPO
        )
        assert refused.returncode != 0 and refusal in refused.stderr


@pytest.mark.slow  # ~60 s: gc_act trained 4 steps, both checkpoints evaluated (benchmarks/learning_curve.py, curve_table.py)
def test_learning_curve_counts_a_lerobot_policys_samples_and_keeps_finished_points(smoke, tmp_path):
    """benchmarks/learning_curve.py on the smoke play: gc_act's samples are steps x batch x its checkpoint's
    windows_per_frame (the play methods' preset value does not reach it), the extra --policy flags reach its
    config, per-task success is kept, a rerun keeps the training and both evaluations, and a larger --steps
    continues the finished training."""
    out, _ = smoke
    curve_dir = tmp_path / "curve"
    command = [
        sys.executable,
        str(REPO / "benchmarks" / "learning_curve.py"),
        "--dataset",
        str(out / "data" / "play_segmented"),
        "--repo-id",
        "local/block2d_play_segmented",
        "--methods",
        "gc_act",
        "--steps",
        "4",
        "--every",
        "2",
        "--batch-size",
        "4",
        "--episodes",
        "1",
        "--policy-flag=--policy.dim_model=64",
        "--policy-flag=--policy.windows_per_frame=2",
        "--out",
        str(curve_dir),
    ]
    stdout = run(command)
    report = json.loads((curve_dir / "learning_curve.json").read_text())
    points = report["curves"]["gc_act"]
    assert [(p["step"], p["samples"]) for p in points] == [(2, 16), (4, 32)]
    assert all(sorted(p["tasks"]) == sorted(TASKS) for p in points)
    assert "--policy.windows_per_frame=8" not in report["policy_flags"]["gc_act"]
    config = json.loads(
        (curve_dir / "gc_act" / "checkpoints" / "000004" / "pretrained_model" / "config.json").read_text()
    )
    assert config["type"] == "gc_act" and config["dim_model"] == 64 and config["windows_per_frame"] == 2
    assert (curve_dir / "learning_curve.png").read_bytes()[:8] == PNG and "gc_act: best" in stdout
    trained = (
        (curve_dir / "gc_act" / "checkpoints" / "000004" / "pretrained_model" / "model.safetensors").stat().st_mtime
    )
    run(command)
    assert (
        curve_dir / "gc_act" / "checkpoints" / "000004" / "pretrained_model" / "model.safetensors"
    ).stat().st_mtime == trained
    # a larger --steps continues the finished training (lerobot-train --resume) instead of starting again
    longer = [*command[: command.index("--steps") + 1], "6", *command[command.index("--steps") + 2 :]]
    assert "continuing 4 -> 6 steps" in run(longer)
    points = json.loads((curve_dir / "learning_curve.json").read_text())["curves"]["gc_act"]
    assert [(p["step"], p["samples"]) for p in points] == [(2, 16), (4, 32), (6, 48)]
    assert all(p["l1"] is not None for p in points)  # the continuation's log gives step 6's
    assert (
        curve_dir / "gc_act" / "checkpoints" / "000004" / "pretrained_model" / "model.safetensors"
    ).stat().st_mtime == trained
    state = curve_dir / "gc_act" / "checkpoints" / "last" / "training_state" / "training_step.json"
    assert json.loads(state.read_text())["step"] == 6

    # benchmarks/curve_table.py: a checkpoint of the curve as a table row beside the benchmark's rows
    table = tmp_path / "table.json"
    run(
        [sys.executable, str(REPO / "benchmarks" / "curve_table.py"), "--row", f"ACT early={curve_dir}@2"]
        + ["--row", f"ACT={curve_dir}", "--benchmark", str(out / "results.json"), "--out", str(table)]
    )
    rows = {row["label"]: row for row in json.loads(table.read_text())["rows"]}
    assert (rows["ACT early"]["steps"], rows["ACT early"]["samples"], rows["ACT early"]["windows_per_frame"]) == (
        2,
        16,
        2,
    )
    assert rows["ACT"]["steps"] == 6 and rows["ACT"]["tasks"]["lift"]["per_seed"] == [points[2]["tasks"]["lift"]]
    assert (
        rows["PLATO"]["samples"]
        == rows["PLATO"]["steps"] * rows["PLATO"]["batch_size"] * rows["PLATO"]["windows_per_frame"]
    )
    shutil.copytree(curve_dir, tmp_path / "curve_again")  # the same seed twice is not two seeds
    refused = run(
        [sys.executable, str(REPO / "benchmarks" / "curve_table.py"), "--row", f"ACT={tmp_path}/curve*"]
        + ["--out", str(table)],
        ok=False,
    )
    assert "the runs repeat a seed ([0, 0])" in refused


def test_learning_curve_refuses_to_continue_a_run_whose_learning_rate_schedule_is_sized_to_its_steps(smoke, tmp_path):
    """Diffusion Policy's cosine schedule spans the run's --steps: continuing a finished run to more steps would
    not be a longer run, so a larger --steps over it is refused before anything trains."""
    out, _ = smoke
    run_dir = tmp_path / "curve" / "gc_diffusion"
    (run_dir / "checkpoints" / "last" / "training_state").mkdir(parents=True)
    (run_dir / "checkpoints" / "last" / "training_state" / "training_step.json").write_text('{"step": 4}')
    run_dir.with_suffix(".train.log").write_text("")
    refused = run(
        [
            sys.executable,
            str(REPO / "benchmarks" / "learning_curve.py"),
            "--dataset",
            str(out / "data" / "play_segmented"),
        ]
        + ["--repo-id", "local/block2d_play_segmented", "--methods", "gc_diffusion", "--steps", "6", "--every", "2"]
        + ["--out", str(tmp_path / "curve")],
        ok=False,
    )
    assert "learning-rate schedule is sized to the total steps" in refused and "use another --out" in refused
    assert not (run_dir / "checkpoints" / "000006").exists()


def write_curve(folder: Path, seed: int, flags: list[str]) -> None:
    """A finished learning_curve.py run of gc_diffusion (one checkpoint) as that script writes it."""
    tasks = dict.fromkeys(("push_left", "push_right", "pull_left", "pull_right", "lift", "tip", "side_rotate"), 0.5)
    args = {"world": "block2d", "batch_size": "64", "steps": "6", "episodes": "2", "seed": str(seed)}
    point = {"step": 6, "samples": 384, "success": 50.0, "l1": None, "tasks": tasks}
    folder.mkdir()
    (folder / "learning_curve.json").write_text(
        json.dumps({"args": args, "policy_flags": {"gc_diffusion": flags}, "curves": {"gc_diffusion": [point]}})
    )


def test_curve_table_compares_the_settings_a_run_really_trained_with(tmp_path):
    """A default named explicitly, or a flag overridden back, is the same recipe; another value is not."""
    write_curve(tmp_path / "run_seed0", 0, ["--policy.down_dims=[64,128,256]", "--policy.n_action_steps=8"])
    write_curve(
        tmp_path / "run_seed1",
        1,
        [
            "--policy.mid_contact_goal=stage_end",
            "--policy.down_dims=[64,128,256]",
            "--policy.mid_contact_goal=as_drawn",
        ],
    )
    table = tmp_path / "table.json"
    command = [sys.executable, str(REPO / "benchmarks" / "curve_table.py"), "--row", f"D={tmp_path}/run_seed*"]
    run(command + ["--out", str(table)])
    (row,) = json.loads(table.read_text())["rows"]
    assert row["policy_flags"] == ["--policy.down_dims=[64,128,256]"] and row["average"]["per_seed"] == [0.5, 0.5]
    write_curve(tmp_path / "run_seed2", 2, ["--policy.down_dims=[64,128,256]", "--policy.mid_contact_goal=stage_end"])
    refused = run(command + ["--out", str(table)], ok=False)
    assert "the runs differ in their policy settings" in refused and "'mid_contact_goal': 'stage_end'" in refused


def test_the_example_loads_the_shipped_plato_with_no_arguments(tmp_path):
    """A fresh clone's `python examples/pretrained_plato.py` rolls out the PLATO in pretrained/block2d/plato."""
    env = {key: value for key, value in os.environ.items() if key != "PLATO_CHECKPOINT"}
    done = subprocess.run(
        [sys.executable, str(REPO / "examples" / "pretrained_plato.py")],
        capture_output=True,
        text=True,
        timeout=900,
        cwd=REPO,
        env={
            **env,
            "OMP_NUM_THREADS": "1",
            "HF_HUB_OFFLINE": "1",
            "PLATO_TASKS": "push_left,lift",
            "PLATO_EPISODES": "1",
            "PLATO_EXAMPLE_OUT": str(tmp_path),
        },
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert "plato:" in done.stdout and "push_left    success" in done.stdout and "lift         success" in done.stdout
    assert (tmp_path / "push_left.gif").read_bytes()[:4] == b"GIF8"
    assert (tmp_path / "prior_latents.png").read_bytes()[:8] == PNG


@pytest.mark.parametrize("world", ["block2d", "block3d_flat", "block3d_platforms"])
def test_shipped_checkpoints_are_small_and_say_how_they_score(world):
    folder = REPO / "pretrained" / world / "plato"
    names = {path.name for path in folder.iterdir()}
    assert {"config.json", "model.safetensors", "README.md"} <= names and "train_config.json" not in names
    assert sum(path.stat().st_size for path in folder.iterdir()) < 5e6  # weights and processors, no optimiser state
    card = (folder / "README.md").read_text()
    assert f"plato-benchmark --world {world} --preset cpu" in card and "| **all** |" in card


def test_diagnose_reports_prior_and_posterior_rollouts(smoke, tmp_path):
    """plato-diagnose on a real checkpoint: every number it reports, in range, for two tasks."""
    out, _ = smoke
    checkpoint = out / "runs" / "plato" / "seed0" / "train" / "checkpoints" / "last" / "pretrained_model"
    report_path = tmp_path / "diagnose.json"
    stdout = run(
        [
            sys.executable,
            "-m",
            "plato_lerobot.scripts.plato_diagnose",
            "--checkpoint",
            str(checkpoint),
            "--dataset",
            str(out / "data" / "play_segmented"),
            "--tasks",
            "push_left,lift",
            "--episodes",
            "2",
            "--output",
            str(report_path),
        ]
    )
    assert "success(posterior)" in stdout and "copy baseline" in stdout
    report = json.loads(report_path.read_text())
    assert list(report["tasks"]) == ["push_left", "lift"] and report["copy_baseline_l1"] > 0
    fit = report["fit_by_frame_kind"]
    assert {"start at rest", "in contact"} <= set(fit)
    assert report["world"] == "block2d" and report["distance_unit"] == "px"
    assert fit["start at rest"]["stay_error"] > 5.0  # a stage that starts at rest goes somewhere
    assert all(row["frames"] > 0 and row["policy_error"] >= 0.0 for row in fit.values())
    for row in report["tasks"].values():
        assert row["demo_speed"] > 10.0  # goal demos move
        assert row["demo_contact_speed"] > 10.0  # and touch the object moving
        assert row["demo_approach_speed"] < 20.0  # the scripted reach stops by the object before it acts
        for source in ("prior", "posterior"):
            assert 0.0 <= row[source]["success"] <= 1.0 and row[source]["speed"] >= 0.0
            assert row[source]["contact_speed"] is None or row[source]["contact_speed"] >= 0.0
            assert row[source]["approach_speed"] is None or row[source]["approach_speed"] >= 0.0
            assert row[source]["demo_first_waypoint_from_robot"] > 5.0  # a reach target, not the ego itself
            assert row[source]["object_closest"] >= 0.0
            assert row[source]["object_past_goal"] is not None  # a push and a lift move the block's centre


def test_diagnose_finds_the_robot_in_every_world():
    """plato-diagnose reads where each world keeps the robot's position and speed from its registry names."""
    from plato_lerobot.benchmark.diagnostics import RobotAxes, frame_kinds
    from plato_lerobot.worlds.registry import WORLDS

    ego = RobotAxes.of(WORLDS["block2d"])
    assert (ego.position, ego.velocity, ego.target, ego.unit) == ([0, 1], [2, 3], [0, 1], "px")
    for name in ("block3d_flat", "block3d_platforms", "mug3d_platforms", "playroom3d"):
        hand = RobotAxes.of(WORLDS[name])
        assert (hand.position, hand.velocity, hand.target, hand.unit) == ([0, 1, 2], [6, 7, 8], [0, 1, 2], "mm"), name
        assert hand.object_position == [0, 1, 2], name  # the (first) object's x, y, z lead its state
    assert ego.object_position == [0, 1]
    # An end-effector at 1 mm/s rests, at 50 mm/s it moves; the first frame starts a stage; contact wins.
    state, action = np.zeros((4, 15), np.float32), np.zeros((4, 7), np.float32)
    state[:, 6] = [0.0, 0.001, 0.05, 0.05]
    kinds = frame_kinds(hand, state, action, np.array([False, False, False, True]), np.array([0, 4]))
    assert kinds.tolist() == [0, 1, 3, 2]
    assert hand.distance(np.array([0.0, 0.0, 0.0]), np.array([0.003, 0.004, 0.0])) == pytest.approx(5.0)  # mm


@pytest.mark.slow  # default suite under 15 minutes on 2 cores; `make test-all` runs it
def test_diagnose_refuses_bad_input_with_the_fix(smoke):
    out, _ = smoke
    checkpoint = out / "runs" / "plato" / "seed0" / "train" / "checkpoints" / "last" / "pretrained_model"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "plato_lerobot.scripts.plato_diagnose",
            "--checkpoint",
            str(checkpoint),
            "--tasks",
            "push_up",
        ],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 2 and "unknown Block2D tasks ['push_up']" in done.stderr, done.stderr
    for args, message in (
        ([str(out)], "no config.json"),
        ([str(checkpoint), "--dataset", str(out / "data" / "play")], "not segmented"),
        ([str(checkpoint), "--policy.flush_horizon=0"], "--policy.flush_horizon must be >= 1"),
    ):
        done = subprocess.run(
            [sys.executable, "-m", "plato_lerobot.scripts.plato_diagnose", "--checkpoint", *args],
            capture_output=True,
            text=True,
        )
        assert done.returncode == 2 and message in done.stderr, done.stderr


def test_notebook_matches_the_script():
    sys.path.insert(0, str(REPO / "examples"))
    try:
        from make_notebook import notebook
    finally:
        sys.path.pop(0)
    stored = json.loads((REPO / "examples" / "pretrained_plato.ipynb").read_text())
    assert stored["cells"] == notebook(REPO / "examples" / "pretrained_plato.py")["cells"], (
        "examples/pretrained_plato.ipynb is stale: run python examples/make_notebook.py"
    )


def test_latent_recall_script_gives_the_benchmarks_numbers(smoke, tmp_path):
    """benchmarks/latent_recall.py on the benchmark's own checkpoints and windows: the same recall."""
    out, _ = smoke
    runs = out / "runs"
    table = tmp_path / "recall.json"
    stdout = run(
        [
            sys.executable,
            REPO / "benchmarks" / "latent_recall.py",
            "--dataset",
            out / "data" / "play_segmented",  # smoke has no held-out play: its figure uses the training play
            "--max-points",
            "100",
            "--out",
            table,
            *(
                f"{m}={runs / m / 'seed0' / 'train' / 'checkpoints' / 'last' / 'pretrained_model'}"
                for m in ("plato", "play_lmp")
            ),
        ]
    )
    assert "| primitive | interactions | plato | play_lmp |" in stdout and "mean over primitives" in stdout
    assert json.loads(table.read_text()) == json.loads((out / "latents_tsne.json").read_text())
    script = [sys.executable, REPO / "benchmarks" / "latent_recall.py"]
    assert "NAME=PATH" in run([*script, "--dataset", out, "x"], ok=False)
    assert "not a LeRobotDataset root" in run([*script, "--dataset", out, "a=b"], ok=False)
    no_model = run([*script, "--dataset", out / "data" / "play_segmented", f"a={out}"], ok=False)
    assert "no config.json" in no_model and "Traceback" not in no_model


def test_goal_timing_counts_the_goals_caught_mid_contact(smoke, tmp_path):
    """benchmarks/goal_timing.py on the smoke play: a share of each sampler's goals lies inside a contact."""
    out, _ = smoke
    table = tmp_path / "goal_timing.json"
    script = [sys.executable, REPO / "benchmarks" / "goal_timing.py"]
    stdout = run([*script, "--dataset", out / "data" / "play_segmented", "--draws", "5000", "--out", table])
    assert stdout.count("| primitive | goals drawn | mid-contact |") == 2
    report = json.loads(table.read_text())
    for sampler in ("plato", "windows"):
        assert 0.0 < report[sampler]["all"] < 1.0, sampler  # play pushes through contacts; not every goal is in one
        assert all(row["draws"] > 0 for row in report[sampler]["per_primitive"].values())
    assert "not a LeRobotDataset root" in run([*script, "--dataset", out], ok=False)


def test_scripted_success_redraws_the_tasks_primitive_and_keeps_what_it_measured(tmp_path):
    """The demonstrator's fresh draws reach most Block2D push goals (92 % over 1,000 seeds), from the
    evaluation's own seeds; a rerun adds no row and prints the table."""
    out = tmp_path / "scripted.jsonl"
    command = [sys.executable, REPO / "benchmarks" / "scripted_success.py", "--world", "block2d"]
    command += ["--tasks", "push_left", "--seeds", "6", "--out", out]
    run(command)
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert {r["seed"] for r in rows} == set(range(100_000, 100_006))
    assert sum(r["scripted_success"] for r in rows) >= 4
    assert all(r["steps"] <= r["goal_demo_length"] + 50 for r in rows)  # lerobot-eval's limit: demo + 50 steps
    assert "| block2d | push_left | 6 |" in run(command)
    assert len(out.read_text().splitlines()) == 6
    script = [sys.executable, REPO / "benchmarks" / "scripted_success.py"]
    for bad, reason in ((["--tasks", "lfit"], "block2d has the tasks"), (["--seeds", "0"], "must be above 0")):
        refused = run([*script, "--world", "block2d", *bad, "--out", tmp_path / "x.jsonl"], ok=False)
        assert reason in refused and "Traceback" not in refused
    assert not (tmp_path / "x.jsonl").exists()
    assert "no such result file" in run([*script, "--summarise", tmp_path / "x.jsonl"], ok=False)


def test_test_time_periods_re_evaluate_a_checkpoint_and_never_retrain_it():
    """A changed re-plan or GRU-reset period changes how a trained policy acts, not what it learned:
    a rerun redoes the evaluation (and diagnosis) only, also of stages made before the two were kept apart."""
    from plato_lerobot.benchmark.results import row_flags
    from plato_lerobot.benchmark.runner import setting_differences

    trained_before = {"steps": 3000, "policy_flags": ["--policy.horizon=20", "--policy.replan_horizon=20"]}
    trained_now = {"steps": 3000, "policy_flags": ["--policy.horizon=20"]}
    assert setting_differences(trained_before, trained_now) == []
    assert setting_differences(trained_before, {**trained_now, "steps": 12}) == ["steps 3000 (this run: 12)"]
    evaluated_before = {"episodes_per_task": 20, "eval_flags": [], "train": trained_before}
    periods = ["--policy.replan_horizon=20", "--policy.flush_horizon=10"]
    evaluation_now = {"episodes_per_task": 20, "eval_flags": [], "test_time_flags": periods, "train": trained_now}
    assert setting_differences(evaluated_before, evaluation_now) == [
        f"test_time_flags ['--policy.replan_horizon=20'] (this run: {periods!r})"
    ]
    assert setting_differences(evaluated_before, {**evaluation_now, "test_time_flags": periods[:1]}) == []
    assert row_flags(trained_before, {}) == trained_before["policy_flags"]  # acted with its training's flags
    assert row_flags(trained_now, evaluation_now) == ["--policy.horizon=20", *periods]


def test_tsne_separates_clusters():
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.normal(centre, 1.0, (40, 8)) for centre in (0.0, 6.0, 12.0)])
    y = tsne(x, perplexity=15, iterations=400)
    labels = np.repeat([0, 1, 2], 40)
    centres = np.stack([y[labels == k].mean(0) for k in range(3)])
    spread = max(np.linalg.norm(y[labels == k] - centres[k], axis=1).mean() for k in range(3))
    gaps = [np.linalg.norm(centres[i] - centres[j]) for i in range(3) for j in range(i + 1, 3)]
    # Separated clusters: a point's 5 nearest neighbours share its cluster (0.33 for a random embedding), and
    # the centres lie apart by more than twice a cluster's mean radius. (3x held on one machine and failed on
    # another, 81.4 vs 3 x 27.6: the embedding's last bits follow the BLAS kernels.)
    distances = np.linalg.norm(y[:, None] - y[None], axis=2)
    np.fill_diagonal(distances, np.inf)
    purity = (labels[np.argsort(distances, axis=1)[:, :5]] == labels[:, None]).mean()
    assert purity >= 0.95 and min(gaps) > 2 * spread


def test_primitive_recall_tells_a_separate_primitive_from_one_lost_among_another():
    """The t-SNE's number: "tip" drawn inside "push"'s cloud scores low, a cluster of its own scores 1."""
    rng = np.random.default_rng(0)
    push, lift = rng.normal(0.0, 1.0, (150, 4)), rng.normal(6.0, 1.0, (60, 4))
    tip_among_pushes = rng.normal(0.0, 1.0, (20, 4))  # over 20 such draws, tip's recall was 0-0.1
    labels = np.array(["push"] * 150 + ["lift"] * 60 + ["tip"] * 20)
    recall = primitive_recall(np.concatenate([push, lift, tip_among_pushes]), labels)
    assert recall["lift"] == 1.0 and recall["push"] > 0.9 and recall["tip"] < 0.3
    tip_apart = rng.normal(-6.0, 1.0, (20, 4))
    assert primitive_recall(np.concatenate([push, lift, tip_apart]), labels)["tip"] == 1.0


def test_object_travel_tells_an_overshoot_from_a_stop_short():
    """A Block2D lift whose goal is 50 px up: one run goes to 80 and falls back, one stops at 20."""
    from plato_lerobot.benchmark.diagnostics import RobotAxes, object_travel
    from plato_lerobot.worlds.registry import WORLDS

    ego, goal = RobotAxes.of(WORLDS["block2d"]), np.array([100.0, 150.0])
    overshoot = np.array([[100.0, 100.0], [100.0, 140.0], [103.0, 180.0], [100.0, 100.0]])
    short = np.array([[100.0, 100.0], [100.0, 110.0], [100.0, 120.0]])
    assert object_travel(ego, overshoot, goal) == pytest.approx({"object_closest": 10.0, "object_past_goal": 30.0})
    assert object_travel(ego, short, goal) == pytest.approx({"object_closest": 30.0, "object_past_goal": -30.0})
    turned_in_place = object_travel(ego, overshoot[:1].repeat(3, axis=0), overshoot[0] + 2.0)  # a rotation task
    assert turned_in_place["object_past_goal"] is None and turned_in_place["object_closest"] == pytest.approx(
        2.83, 0.01
    )
    hand = RobotAxes.of(WORLDS["block3d_platforms"])  # metres in, mm out
    lift = np.array([[0.5, 0.0, 0.02], [0.5, 0.0, 0.05], [0.5, 0.0, 0.03]])
    assert object_travel(hand, lift, np.array([0.5, 0.0, 0.12]))["object_past_goal"] == pytest.approx(-70.0)


def test_speed_at_contact_is_over_the_first_contact_frames_and_absent_without_contact():
    from plato_lerobot.benchmark.diagnostics import approach_speed, contact_speed, summarise
    from plato_lerobot.benchmark.results import summarise_diagnoses

    speeds, contacts = [1, 2, 3, 4, 5, 6, 7], [False, True, True, False, True, True, True]
    assert contact_speed(speeds, contacts) == pytest.approx(4.6)  # frames 2, 3, 5, 6, 7
    assert contact_speed(speeds, [False] * 7) is None
    # the slowest of the 5 frames before the first contact: a stop before the strike, or a glide
    braked = [90, 60, 30, 8, 5, 6, 110, 100]
    assert approach_speed(braked, [False] * 6 + [True, True]) == 5
    assert approach_speed([40.0] * 8, [False] * 6 + [True, True]) == 40.0
    assert approach_speed([3, 50], [False, True]) == 3  # fewer frames before it than 5
    assert approach_speed(speeds, [True] * 7) is None and approach_speed(speeds, [False] * 7) is None
    touched = {"success": 1.0, "speed": 2.0, "contact_speed": 30.0, "approach_speed": 12.0}
    missed = {"success": 0.0, "speed": 4.0, "contact_speed": None, "approach_speed": None}
    rows = [
        {"prior": touched, "demo_speed": 5.0, "demo_contact_speed": 50.0, "demo_approach_speed": 4.0},
        {"prior": missed, "demo_speed": 7.0, "demo_contact_speed": 70.0, "demo_approach_speed": None},
    ]
    task = summarise(rows)
    assert (
        task["prior"]["contact_speed"] == 30.0 and task["prior"]["speed"] == 3.0 and task["demo_contact_speed"] == 60.0
    )
    assert task["demo_approach_speed"] == 4.0  # the demo without a contact left out
    never = summarise([{"prior": missed, "demo_speed": 5.0, "demo_contact_speed": 50.0, "demo_approach_speed": 3.0}])
    assert never["prior"]["contact_speed"] is None
    report = {"seed": 0, "episodes_per_task": 2, "distance_unit": "px", "tasks": {"push": task, "tip": never}}
    summary = summarise_diagnoses([report])
    assert summary["robot_contact_speed"] == 30.0  # the task without a contact left out
    assert summary["robot_approach_speed"] == 12.0 and summary["demo_approach_speed"] == pytest.approx(3.5)


def test_mean_se_and_eval_parsing():
    assert mean_se([50.0]) == (50.0, None)
    mean, se = mean_se([40.0, 60.0])
    assert mean == 50.0 and abs(se - 10.0) < 1e-9
    info = {
        "per_task": [
            {"task_group": "lift", "task_id": 0, "metrics": {"successes": [True, False, True]}},
            {"task_group": "tip", "task_id": 0, "metrics": {"successes": [False]}},
        ],
        "per_group": {"lift": {"pc_success": 66.7, "n_episodes": 3, "video_paths": ["a.mp4"]}},
        "overall": {"pc_success": 50.0},
    }
    parsed = parse_eval_info(info)
    assert parsed["tasks"]["lift"]["n_episodes"] == 3 and abs(parsed["tasks"]["lift"]["success"] - 2 / 3) < 1e-9
    assert parsed["tasks"]["tip"]["success"] == 0.0 and parsed["overall_success"] == 0.5


def seed_runs(seeds: list[int], tasks: list[str]) -> tuple[list[dict], list[dict]]:
    """Training and evaluation records of PLATO as the benchmark's stages keep them, for ``seeds``."""
    trainings = [
        {
            "method": "plato",
            "seed": s,
            "train_s": 100.0 + 7 * s,
            "samples_per_s": 300.0 - s,
            "steps": 3000,
            "batch_size": 16,
            "final_l1": 0.04 + s / 100,
            "data_fraction": 0.01,
            "windows_per_frame": 8,
            "policy_flags": ["--policy.input_clip=10.0"],
        }
        for s in seeds
    ]
    evals = [
        {
            "method": "plato",
            "seed": s,
            "eval_s": 600.0 + s,
            "tasks": {t: {"success": ((s + 3 * i) % 5) / 10, "n_episodes": 10} for i, t in enumerate(tasks)},
        }
        for s in seeds
    ]
    return trainings, evals


def test_merged_seed_ranges_give_the_table_of_all_seeds_at_once(tmp_path):
    """benchmarks/merge_results.py: seeds 0-1 and seed 2, run apart, make the 3-seed table (cells exact)."""
    from plato_lerobot.benchmark.results import aggregate
    from plato_lerobot.scripts.plato_benchmark import world_tasks

    tasks = world_tasks("block3d_platforms")

    def table(seeds, order=None, **preset):
        trainings, evals = seed_runs(seeds, tasks)
        committed = json.loads((REPO / "docs" / "results" / "block3d_platforms_cpu.json").read_text())["preset"]
        preset = {**committed, "seeds": seeds, **preset}
        return aggregate("block3d_platforms", tasks, ["plato"], trainings, evals[:: order or 1], preset, 0.0307)

    # the preset's prose (its time estimate) may change between the parts, as the diagnosis episodes may
    whole, parts = table([0, 1, 2]), [table([0, 1]), table([2], diagnose_episodes=0, description="about 6 h")]
    for i, part in enumerate(parts):
        (tmp_path / f"part{i}.json").write_text(json.dumps(part))
    out = tmp_path / "merged"
    run(
        [
            sys.executable,
            str(REPO / "benchmarks" / "merge_results.py"),
            str(tmp_path / "part1.json"),
            str(tmp_path / "part0.json"),
            "--out",
            str(out),
        ]
    )
    merged = json.loads((out / "results.json").read_text())
    row, expected = merged["methods"][0], whole["methods"][0]
    assert merged["preset"]["seeds"] == [0, 1, 2] and row["seeds"] == [0, 1, 2]
    for task in tasks:
        for key in ("mean", "se", "per_seed", "n_seeds", "n_episodes", "paper_mean"):
            assert row["tasks"][task][key] == pytest.approx(expected["tasks"][task][key]), (task, key)
    assert row["average"] == pytest.approx(expected["average"])
    assert row["train_s_mean"] == pytest.approx(expected["train_s_mean"]) and row["train_s_se"] is None
    assert "Merged from" in (out / "results.md").read_text() and (out / "success_bars.png").exists()
    # evaluations listed out of seed order still give per_seed in the order of seeds
    assert table([0, 1, 2], order=-1)["methods"][0]["tasks"] == expected["tasks"]

    def refusal(*tables) -> str:
        paths = [tmp_path / f"refused{i}.json" for i in range(len(tables))]
        for path, refused in zip(paths, tables, strict=True):
            path.write_text(json.dumps(refused))
        return run(
            [sys.executable, REPO / "benchmarks" / "merge_results.py", *paths, "--out", tmp_path / "refused"], ok=False
        )

    assert "a seed appears in more than one part" in refusal(parts[0], table([1, 2]))
    assert "preset steps: 3000" in refusal(parts[0], table([2], steps=400))
    other_play = {**parts[1], "copy_baseline_l1": 0.05}
    assert "copy_baseline_l1: 0.0307" in refusal(parts[0], other_play)
    assert "is not a plato-benchmark results.json" in refusal(parts[0], {"rows": []})  # e.g. an ablation's json
    missing = run(
        [
            sys.executable,
            REPO / "benchmarks" / "merge_results.py",
            tmp_path / "part0.json",
            tmp_path / "absent.json",
            "--out",
            tmp_path / "refused",
        ],
        ok=False,
    )
    assert "cannot read" in missing and "absent.json" in missing and "Traceback" not in missing
    assert not (tmp_path / "refused" / "results.json").exists()


def test_every_world_has_a_benchmark_in_the_papers_task_order():
    """The benchmark runs every registered world, its tasks in the paper's column order."""
    from plato_lerobot.scripts.plato_benchmark import build_parser, world_tasks
    from plato_lerobot.worlds.registry import WORLDS

    world_choices = next(action.choices for action in build_parser()._actions if action.dest == "world")
    assert sorted(world_choices) == sorted(WORLDS)
    for world, spec in WORLDS.items():
        assert world_tasks(world) == list(spec.paper.tasks if spec.paper else spec.tasks()), world


def test_3d_cpu_preset_evaluates_fewer_episodes_and_flags_override_it():
    """A 3D episode is ~25x slower than a Block2D one: the cpu preset halves its evaluation there only."""
    from plato_lerobot.scripts.plato_benchmark import build_parser, resolve_preset

    parser = build_parser()
    block2d = resolve_preset(parser.parse_args(["--preset", "cpu", "--output", "o"]))
    flat = resolve_preset(parser.parse_args(["--world", "block3d_flat", "--preset", "cpu", "--output", "o"]))
    flagged = resolve_preset(
        parser.parse_args(["--world", "block3d_flat", "--preset", "cpu", "--output", "o", "--episodes-per-task", "20"])
    )
    assert (block2d.episodes_per_task, flat.episodes_per_task, flagged.episodes_per_task) == (20, 10, 20)
    assert (block2d.diagnose_episodes, flat.diagnose_episodes) == (10, 3)
    assert flat.steps == block2d.steps and flat.windows_per_frame == block2d.windows_per_frame


def test_method_steps_override_one_method_and_bad_values_name_the_form(capsys):
    """--method-steps: an equal wall-clock budget gives ACT / Diffusion their own step count."""
    from plato_lerobot.scripts.plato_benchmark import build_parser, resolve_preset

    parser = build_parser()
    preset = resolve_preset(
        parser.parse_args(["--preset", "cpu", "--output", "o", "--method-steps", "gc_act=3700", "gc_diffusion=2200"])
    )
    assert (preset.steps_for("plato"), preset.steps_for("gc_act"), preset.steps_for("gc_diffusion")) == (
        3000,
        3700,
        2200,
    )
    for bad in ("act=100", "gc_act=", "gc_act=-5", "gc_act"):
        with pytest.raises(SystemExit):
            parser.parse_args(["--output", "o", "--method-steps", bad])
        assert "METHOD=STEPS" in capsys.readouterr().err
    from plato_lerobot.scripts.plato_benchmark import main

    with pytest.raises(SystemExit):
        main(["--output", "o", "--methods", "plato", "--method-steps", "gc_act=5"])
    assert "which this run does not train" in capsys.readouterr().err


@pytest.mark.slow
def test_block3d_flat_smoke_benchmark(tmp_path):
    """The 3D worlds through the same stages (about 4 minutes on 2 cores)."""
    out = tmp_path / "smoke3d"
    stdout = run([*benchmark_command(), "--world", "block3d_flat", "--preset", "smoke", "--output", str(out)])
    assert "| PLATO (paper) |" in stdout and "Push-F" in stdout
    results = json.loads((out / "results.json").read_text())
    assert results["tasks"] == ["push_forward", "push_left", "push_backward", "push_right", "rotate_pos", "rotate_neg"]
    for row in results["methods"]:
        diagnosed = row["diagnose"]  # plato-diagnose in 3D: 1 episode per task in smoke, distances in mm
        assert diagnosed["unit"] == "mm" and diagnosed["demo_speed"] > 10.0 and diagnosed["robot_speed"] >= 0.0
        assert all(row["tasks"][t]["n_episodes"] == 2 for t in results["tasks"])


@pytest.mark.slow
@pytest.mark.timeout(2500)  # over pytest's 900 s: a 3D evaluation episode costs seconds on a loaded core
def test_mug3d_platforms_smoke_benchmark(tmp_path):
    """Mug3D-Platforms through every stage, the paper's table beside ours."""
    out = tmp_path / "smoke_mug"
    stdout = run(
        [*benchmark_command(), "--world", "mug3d_platforms", "--preset", "smoke", "--output", str(out)], timeout=2400
    )
    assert "| PLATO (paper) |" in stdout and "Rot(+)" in stdout and "Lift-B" in stdout
    results = json.loads((out / "results.json").read_text())
    assert results["tasks"] == [
        "push_forward",
        "push_left",
        "push_backward",
        "push_right",
        "rotate_pos",
        "rotate_neg",
        "lift_forward",
        "lift_left",
        "lift_backward",
        "lift_right",
    ]
    for row in results["methods"]:
        assert all(row["tasks"][t]["n_episodes"] == 2 for t in results["tasks"])


@pytest.mark.slow
@pytest.mark.timeout(3700)  # Playroom3D's task resets run a primitive and often redraw: the slowest world
def test_playroom3d_smoke_benchmark(tmp_path):
    """Playroom3D through every stage, the paper's table beside ours."""
    from plato_lerobot.worlds.playroom3d.env import TASKS

    out = tmp_path / "smoke_playroom"
    stdout = run(
        [*benchmark_command(), "--world", "playroom3d", "--preset", "smoke", "--output", str(out)], timeout=3600
    )
    assert "| PLATO (paper) |" in stdout and "Cab-C" in stdout
    results = json.loads((out / "results.json").read_text())
    assert results["tasks"] == list(TASKS)
    for row in results["methods"]:
        assert all(row["tasks"][t]["n_episodes"] == 2 for t in results["tasks"])


@pytest.mark.parametrize(
    "flag",
    [["--steps", "0"], ["--steps", "-5"], ["--episodes-per-task", "0"], ["--hours-of-play", "nan"], ["--jobs", "0"]],
)
def test_budgets_of_nothing_are_refused_when_parsed(flag, tmp_path, capsys):
    """``--steps 0`` trained the config's 100,000 steps; ``--steps -5`` left a 0-step stage marked done."""
    from plato_lerobot.scripts import plato_benchmark as cli

    with pytest.raises(SystemExit) as exit_:
        cli.main(["--output", str(tmp_path / "b"), *flag])
    assert exit_.value.code == 2 and f"argument {flag[0]}: must be above 0" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()


@pytest.mark.parametrize("background", [False, True])
def test_a_second_benchmark_in_one_output_refuses_naming_the_pid(background, tmp_path, capsys):
    """Two benchmarks in one --output trained, evaluated and wrote results over each other's stages."""
    from plato_lerobot.datasets.lock import writer_lock
    from plato_lerobot.scripts import plato_benchmark as cli

    out = tmp_path / "bench"
    with writer_lock(out):  # this test's process stands for a benchmark running there
        with pytest.raises(SystemExit) as exit_:
            cli.main(["--preset", "smoke", "--output", str(out), *(["--background"] if background else [])])
        message = capsys.readouterr().err
    assert exit_.value.code == 2, message
    assert f"{out.resolve()} is being written by another process (PID {os.getpid()}, lock " in message
    assert "Ctrl-C keeps its finished stages), then rerun the same command to resume it." in message
    assert not out.exists(), "nothing written, no benchmark.log, no process detached"


def smoke_copy(smoke, tmp_path) -> tuple[Path, list[str]]:
    out = tmp_path / "copy"
    shutil.copytree(smoke[0], out)
    return out, [*benchmark_command(), "--world", "block2d", "--preset", "smoke", "--output", str(out), "--no-tsne"]


@pytest.mark.slow  # default suite under 15 minutes on 2 cores; `make test-all` runs it
def test_a_rerun_with_other_settings_refuses_naming_each_difference(smoke, tmp_path):
    """A rerun kept 400-step stages under a 20-step label ('done before, kept') and relabelled results.json."""
    out, command = smoke_copy(smoke, tmp_path)
    before = (out / "runs" / "plato" / "seed0" / "train.done.json").read_text()
    for flag, difference in (
        (["--steps", "12"], "was made with steps 10 (this run: 12)"),
        (["--episodes-per-task", "1"], "was made with episodes_per_task 2 (this run: 1)"),
    ):
        done = subprocess.run([*command, *flag], capture_output=True, text=True, cwd=REPO)
        assert done.returncode == 2, done.stderr[-3000:]
        assert difference in done.stderr and "another --output" in done.stderr and "--redo" in done.stderr
    assert (out / "runs" / "plato" / "seed0" / "train.done.json").read_text() == before, "nothing replaced"


def test_a_rerun_with_another_segmentation_refuses(smoke, tmp_path):
    out, command = smoke_copy(smoke, tmp_path)
    done = subprocess.run(
        [*command, "--segmentation", "motion", "--false-contact", "4"], capture_output=True, text=True, cwd=REPO
    )
    assert done.returncode == 1 and "another --output" in done.stderr
    assert (
        "segmentation 'contact' (this run: 'motion')" in done.stderr
        and "false_contact 0.0 (this run: 4.0)" in done.stderr
    )
    made = json.loads((out / "data" / "play_segmented.done.json").read_text())
    assert made["segmentation"] == "contact" and made["false_contact"] == 0.0


def test_a_rerun_with_other_kind_weights_refuses_and_bad_ones_are_named(smoke, tmp_path, capsys):
    out, command = smoke_copy(smoke, tmp_path)
    done = subprocess.run([*command, "--kind-weights", "tip=8"], capture_output=True, text=True, cwd=REPO)
    assert done.returncode == 2 and "another --output" in done.stderr
    assert "recorded with kind_weights {} (this run: {'tip': 8.0})" in done.stderr
    assert json.loads((out / "data" / "play.done.json").read_text())["kind_weights"] == {}
    from plato_lerobot.scripts.plato_benchmark import main

    with pytest.raises(SystemExit):
        main(["--world", "block3d_flat", "--output", str(tmp_path / "o"), "--kind-weights", "tip=8"])
    assert "Unknown primitive kind(s) ['tip'] for 'block3d_flat'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.mark.slow  # ~2 min: a smoke benchmark of PLATO on play segmented without the contact sensor
def test_smoke_benchmark_segmented_by_motion(tmp_path):
    out = tmp_path / "motion"
    run(
        [
            *benchmark_command(),
            "--world",
            "block2d",
            "--preset",
            "smoke",
            "--methods",
            "plato",
            "--segmentation",
            "motion",
            "--no-tsne",
            "--output",
            str(out),
        ]
    )
    assert json.loads((out / "data" / "play_segmented.done.json").read_text())["segmentation"] == "motion"
    assert "--from-motion" in (out / "logs" / "segment_play.log").read_text().splitlines()[0]
    assert "without the contact sensor" in (out / "results.md").read_text()
    assert (
        json.loads((out / "runs" / "plato" / "seed0" / "train.done.json").read_text())["settings"]["segmentation"]
        == "motion"
    )


@pytest.mark.slow  # ~45 s: a retraining and its evaluation
def test_redo_replaces_the_stages_made_with_other_settings(smoke, tmp_path):
    out, command = smoke_copy(smoke, tmp_path)
    stdout = run([*command, "--methods", "play_gcbc", "--steps", "12", "--redo", "train"])
    assert "redone (--redo train)" in stdout
    trained = json.loads((out / "runs" / "play_gcbc" / "seed0" / "train.done.json").read_text())
    evaluated = json.loads((out / "runs" / "play_gcbc" / "seed0" / "eval.done.json").read_text())
    assert trained["steps"] == 12 and evaluated["settings"]["train"]["steps"] == 12
    assert json.loads((out / "results.json").read_text())["preset"]["steps"] == 12


def children_of(pid: int) -> list[psutil.Process]:
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def command_line(process: psutil.Process) -> str:
    try:
        return " ".join(process.cmdline())
    except psutil.Error:  # ended (or a zombie) since it was listed
        return ""


def start_benchmark_until_training(out: Path) -> tuple[subprocess.Popen, psutil.Process]:
    """A smoke benchmark in its own process, returned once its first lerobot-train is running."""
    process = subprocess.Popen(
        [
            *benchmark_command(),
            "--world",
            "block2d",
            "--preset",
            "smoke",
            "--output",
            str(out),
            "--no-tsne",
            "--steps",
            "100000",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )
    deadline = time.time() + 300
    while time.time() < deadline and process.poll() is None:
        trainers = [c for c in children_of(process.pid) if "lerobot-train" in command_line(c)]
        if trainers:
            return process, trainers[0]
        time.sleep(0.5)
    raise AssertionError(f"no lerobot-train started: {process.communicate(timeout=60)}")


@pytest.fixture
def benchmarks_started():
    """Processes a test starts, killed with whatever they started when it ends (a failed test leaves none)."""
    started: list[subprocess.Popen] = []
    yield started
    for process in started:
        for child in children_of(process.pid):
            with contextlib.suppress(psutil.Error):
                child.kill()
        process.kill()
        process.communicate()


@pytest.mark.slow  # ~40 s: two benchmark start-ups
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc through psutil")
def test_ctrl_c_stops_the_commands_with_one_line_and_sigkill_leaves_no_orphan(tmp_path, benchmarks_started):
    out = tmp_path / "bench"
    process, trainer = start_benchmark_until_training(out)
    benchmarks_started.append(process)
    process.send_signal(signal.SIGINT)  # to the benchmark alone, as `kill -INT`; a terminal signals the whole group
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr[-3000:]
    assert stderr.strip().splitlines()[-1].startswith("plato-benchmark interrupted") and "Traceback" not in stderr
    psutil.wait_procs([trainer], timeout=30)
    assert not trainer.is_running(), "lerobot-train outlived the benchmark"

    process, trainer = start_benchmark_until_training(out)  # the rerun keeps the recorded play
    benchmarks_started.append(process)
    second = subprocess.run(
        [*benchmark_command(), "--preset", "smoke", "--output", str(out)], capture_output=True, text=True, cwd=REPO
    )
    assert second.returncode == 2 and f"another process (PID {process.pid}," in second.stderr, second.stderr[-3000:]
    assert trainer.is_running(), "the refused benchmark left the running one alone"
    process.kill()
    process.communicate(timeout=60)
    gone, alive = psutil.wait_procs([trainer], timeout=30)
    assert not alive, "lerobot-train outlived a SIGKILL of the benchmark (an orphan)"


def record_lift_play(tmp_path) -> Path:
    """Two episodes of Block3D-Platforms play that lifts ten times as often as it pushes, segmented."""
    raw, segmented = tmp_path / "play", tmp_path / "play_segmented"
    run([BIN / "plato-record", "--world", "block3d_platforms", "--episodes", "2", "--seed", "0",
         "--kind-weights", "lift=10", "--root", raw, "--repo-id", "local/lift_play"])  # fmt: skip
    run([BIN / "plato-segment", "--input", raw, "--output", segmented])
    return segmented


def grasp_failures(tmp_path, checkpoint: str, world: str, *tasks: str, play: str | None = None) -> dict:
    """benchmarks/grasp_failures.py on a shipped checkpoint, one episode per task; its JSON report."""
    out = tmp_path / f"{world}.json"
    extra = ["--play", play] if play else []
    run([sys.executable, "benchmarks/grasp_failures.py", checkpoint, "--world", world, "--episodes", "1",
         "--tasks", *tasks, "--out", out, *extra])  # fmt: skip
    report = json.loads(out.read_text())
    assert sorted(report["summary"]) == sorted(tasks)
    for row in report["episodes"]:
        error = row["grasp_axis_error_deg"]
        assert (error is None) == (not row["closed_at_object"]) and (error is None or -45 <= error < 45), row
        # The measures read the scripted grasp as it is: square to a face, holding still while it closes.
        assert row["demo_grasp_axis_error_deg"] is not None and abs(row["demo_grasp_axis_error_deg"]) < 5, row
        assert row["demo_drift_while_closing_mm"] < 5, row
    return report


def test_grasp_failures_sorts_the_shipped_3d_platos_rotations(tmp_path):
    report = grasp_failures(tmp_path, "pretrained/block3d_flat/plato", "block3d_flat", "rotate_pos", "rotate_neg")
    for row in report["episodes"]:
        turned_against = np.sign(row["object_turn_deg"]) != np.sign(row["goal_turn_deg"])
        assert row["wrong_way"] == bool(turned_against and abs(row["object_turn_deg"]) > 15), row
        assert (row["goal_turn_deg"] > 0) == (row["task"] == "rotate_pos"), row  # the goal turns the named way
    for task, summary in report["summary"].items():
        failed = [row for row in report["episodes"] if row["task"] == task and not row["success"]]
        assert summary["episodes"] == 1 and summary["failures_wrong_way"] == sum(row["wrong_way"] for row in failed)


def test_grasp_failures_sorts_the_shipped_platforms_platos_lifts(tmp_path):
    play = record_lift_play(tmp_path)
    report = grasp_failures(
        tmp_path, "pretrained/block3d_platforms/plato", "block3d_platforms", "lift_left", play=str(play)
    )
    fit = report["play_fit"]
    assert fit["grasps"] >= 4, fit  # lifts drawn ten times as often: every episode grasps
    for mode in ("fed", "fresh"):
        # Every scored frame is one where the scripted label holds the robot still while the fingers close.
        assert fit[mode]["robot_sideways_from_label_mm_median"] < 1.0, fit
        assert fit[mode]["frames"] >= fit["grasps"] * 5 and 0 <= fit[mode]["commanded_closed_%"] <= 100, fit
        assert fit[mode]["sideways_error_mm_median"] <= fit[mode]["sideways_error_mm_p90"], fit
    (row,) = report["episodes"]
    assert row["max_rise_mm"] >= 0 and row["final_error_mm"] >= 0 and "wrong_way" not in row
    lifted = row["max_rise_mm"] >= 20
    summary = report["summary"]["lift_left"]
    assert summary["failures_lifted_but_missed"] == int(lifted and not row["success"])
    assert summary["failures_never_lifted"] == int(not lifted and not row["success"])


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (
            ["pretrained/block2d/plato", "--world", "block3d_platforms"],
            "trained on block2d play, not on block3d_platforms",
        ),
        (["no/such/folder", "--world", "block3d_flat"], "no/such/folder is not a folder"),
        (["pretrained/block3d_flat/plato", "--episodes", "0"], "argument --episodes: must be above 0"),
        (["pretrained/block3d_flat/plato", "--tasks", "push_left"], "['push_left'] are not grasping tasks"),
    ],
)
def test_grasp_failures_refuses_bad_input_in_one_line(args, says):
    output = run([sys.executable, "benchmarks/grasp_failures.py", *args], ok=False)
    assert says in output and "Traceback" not in output, output[-2000:]


def test_grasp_axis_error_is_the_turn_to_the_nearest_face():
    import importlib.util

    spec = importlib.util.spec_from_file_location("grasp_failures", REPO / "benchmarks" / "grasp_failures.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    error = module.grasp_axis_error_degrees
    assert error(np.radians(10), 0.0) == pytest.approx(10)
    assert error(np.radians(100), 0.0) == pytest.approx(10)  # the other face, 90 degrees on
    assert error(np.radians(-170), 0.0) == pytest.approx(10)  # the hand is symmetric
    assert error(np.radians(30), np.radians(-50)) == pytest.approx(-10)
    assert error(np.radians(45), 0.0) == pytest.approx(-45)  # halfway between the two faces
