"""plato-record: real LeRobotDatasets on disk, interruption safety, resume, parallel workers."""

from __future__ import annotations

import contextlib
import http.server
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata

from plato_lerobot import features as F
from plato_lerobot.datasets import record, record_sources
from plato_lerobot.datasets.lock import lock_path
from plato_lerobot.datasets.writer import ImagelessEpisodeWriter, episode_writer
from plato_lerobot.scripts import plato_record


def load(root: Path, repo_id: str = "local/play") -> LeRobotDataset:
    return LeRobotDataset(repo_id, root=root)


def episode_arrays(dataset: LeRobotDataset, key: str) -> list[np.ndarray]:
    columns = dataset.hf_dataset.with_format("numpy")
    values, episodes = np.stack(columns[key]), np.asarray(columns["episode_index"])  # a Column compares row by row
    return [values[episodes == e] for e in np.unique(episodes)]


def test_scripted_recording_is_a_loadable_lerobot_dataset(tmp_path, capsys):
    root = tmp_path / "play"
    plato_record.main(
        ["--world", "block2d", "--episodes", "3", "--root", str(root), "--repo-id", "local/play", "--seed", "0"]
    )
    summary = capsys.readouterr().out
    assert "Recorded 3 episodes" in summary and "frames/s" in summary

    meta = LeRobotDatasetMetadata("local/play", root=root)
    assert meta.total_episodes == 3 and meta.fps == F.FPS
    assert meta.features[F.OBS_STATE]["shape"] == (5,) and meta.features[F.OBS_ENV_STATE]["shape"] == (8,)
    assert meta.features[F.ACTION]["names"] == ["target_x", "target_y", "grab"]
    assert meta.features[F.CONTACT]["dtype"] == "bool"

    dataset = load(root)
    assert len(dataset) == meta.total_frames > 150
    item = dataset[len(dataset) // 2]
    assert item[F.OBS_STATE].shape == (5,) and item[F.ACTION].dtype == torch.float32
    assert item[F.TASK] in {
        "push_left",
        "push_right",
        "pull_left",
        "pull_right",
        "lift",
        "pull_down",
        "tip",
        "left_side_rotate",
        "right_side_rotate",
    }
    batch = next(iter(torch.utils.data.DataLoader(dataset, batch_size=16, shuffle=True)))
    assert batch[F.OBS_ENV_STATE].shape == (16, 8)
    contact = np.concatenate(episode_arrays(dataset, F.CONTACT))
    assert 0.05 < contact.mean() < 0.9, "scripted play touches the block part of the time"
    assert set(meta.stats) >= {F.OBS_STATE, F.OBS_ENV_STATE, F.ACTION, F.CONTACT}

    card = (root / "README.md").read_text()
    assert "Block2D play data" in card and "plato-segment" in card and "Episodes:** 3" in card


def test_lerobot_reads_the_metadata_with_its_own_cli(tmp_path):
    root = tmp_path / "play"
    plato_record.main(["--world", "block2d", "--episodes", "2", "--root", str(root), "--repo-id", "local/play"])
    result = subprocess.run(
        [
            Path(sys.executable).parent / "lerobot-edit-dataset",
            "--repo_id",
            "local/play",
            "--root",
            str(root),
            "--operation.type",
            "info",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "2" in result.stdout


def test_recording_is_deterministic_and_workers_merge_with_lerobot_aggregation(tmp_path, capsys):
    serial, parallel = tmp_path / "serial", tmp_path / "parallel"
    args = ["--world", "block2d", "--episodes", "4", "--repo-id", "local/play", "--seed", "7"]
    plato_record.main([*args, "--root", str(serial)])
    capsys.readouterr()
    plato_record.main([*args, "--root", str(parallel), "--workers", "2"])
    # The parent's bar counts the episodes its workers report, not the two shards.
    bar = capsys.readouterr().err.replace("\r", "\n").splitlines()
    assert any(line.startswith("recording in 2 processes: 100%|") and " 4/4 [" in line for line in bar), bar
    a, b = load(serial), load(parallel)
    assert a.meta.total_episodes == b.meta.total_episodes == 4
    # Workers record episodes 0,2 and 1,3; the merge keeps them as a set of identical episodes.
    key = lambda arrays: sorted((len(x), float(x[0, 0])) for x in arrays)  # noqa: E731
    assert key(episode_arrays(a, F.OBS_ENV_STATE)) == key(episode_arrays(b, F.OBS_ENV_STATE))
    assert not (tmp_path / "parallel.shards").exists()


def test_interrupted_recording_keeps_finished_episodes_and_resumes(tmp_path):
    root = tmp_path / "play"
    command = [
        sys.executable,
        "-m",
        "plato_lerobot.scripts.plato_record",
        "--world",
        "block2d",
        "--episodes",
        "100000",
        "--root",
        str(root),
        "--repo-id",
        "local/play",
    ]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=os.environ.copy())
    first_file = root / "data" / "chunk-000" / "file-000.parquet"
    deadline = time.time() + 120
    while not first_file.exists() and time.time() < deadline and process.poll() is None:
        time.sleep(0.2)
    time.sleep(1.0)  # a few more episodes
    process.send_signal(signal.SIGINT)  # Ctrl-C
    process.communicate(timeout=120)

    dataset = load(root)
    kept = dataset.meta.total_episodes
    assert 1 <= kept < 100000
    assert len(dataset) == dataset.meta.total_frames and dataset[len(dataset) - 1][F.OBS_STATE].shape == (5,)

    with pytest.raises(SystemExit, match="^plato-record: error: .*already holds a dataset. Pass --resume"):
        plato_record.main(
            ["--world", "block2d", "--episodes", str(kept + 2), "--root", str(root), "--repo-id", "local/play"]
        )
    plato_record.main(
        ["--world", "block2d", "--episodes", str(kept + 2), "--root", str(root), "--repo-id", "local/play", "--resume"]
    )
    resumed = load(root)
    assert resumed.meta.total_episodes == kept + 2
    # The resumed episodes are those an uninterrupted run would have recorded (episode i plays seed i).
    fresh = tmp_path / "fresh"
    plato_record.main(
        ["--world", "block2d", "--episodes", str(kept + 2), "--root", str(fresh), "--repo-id", "local/play"]
    )
    for x, y in zip(
        episode_arrays(resumed, F.OBS_ENV_STATE), episode_arrays(load(fresh), F.OBS_ENV_STATE), strict=True
    ):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize(
    "signalled",
    [
        "process group",
        pytest.param("parent only", marks=pytest.mark.slow),
        pytest.param("SIGTERM to the parent", marks=pytest.mark.slow),
    ],
)
@pytest.mark.slow  # default suite under 15 minutes on 2 cores; `make test-all` runs it
def test_ctrl_c_during_parallel_recording_merges_finished_episodes_and_resume_fills_the_gaps(tmp_path, signalled):
    root = tmp_path / "play"
    command = [
        sys.executable,
        "-m",
        "plato_lerobot.scripts.plato_record",
        "--world",
        "block2d",
        "--episodes",
        "100000",
        "--workers",
        "2",
        "--root",
        str(root),
        "--repo-id",
        "local/play",
    ]
    process = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True
    )
    shard_data = [tmp_path / "play.shards" / f"shard-{w}" / "data" / "chunk-000" / "file-000.parquet" for w in range(2)]
    deadline = time.time() + 180
    while not all(f.exists() for f in shard_data) and time.time() < deadline and process.poll() is None:
        time.sleep(0.2)
    time.sleep(1.0)
    if signalled == "process group":
        os.killpg(process.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
    elif signalled == "parent only":
        process.send_signal(signal.SIGINT)  # the parent forwards it to its workers
    else:
        process.send_signal(signal.SIGTERM)  # e.g. a scheduler's stop: forwarded as well
    output, _ = process.communicate(timeout=180)
    expected = signal.SIGTERM if signalled.startswith("SIGTERM") else signal.SIGINT
    assert process.returncode == 128 + expected, output[-3000:]
    assert "--resume" in output

    ids = record.recorded_episode_ids(root)
    assert load(root).meta.total_episodes == len(ids) == len(set(ids)) >= 2
    assert not (tmp_path / "play.shards").exists()
    total = max(ids) + 2  # the workers took every other id, so the interrupted set has gaps below its max
    plato_record.main(
        [
            "--world",
            "block2d",
            "--episodes",
            str(total),
            "--workers",
            "2",
            "--root",
            str(root),
            "--repo-id",
            "local/play",
            "--resume",
        ]
    )
    assert sorted(record.recorded_episode_ids(root)) == list(range(total))
    assert load(root).meta.total_episodes == total


def start_recording(root: Path, *extra: str, **popen) -> subprocess.Popen:
    command = [
        sys.executable,
        "-m",
        "plato_lerobot.scripts.plato_record",
        "--world",
        "block2d",
        "--root",
        str(root),
        "--repo-id",
        "local/play",
        *extra,
    ]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **popen)


def wait_for(path: Path, process: subprocess.Popen, timeout: float = 120) -> None:
    deadline = time.time() + timeout
    while not path.exists() and time.time() < deadline and process.poll() is None:
        time.sleep(0.05)
    assert path.exists(), f"{path} never appeared"


def kill_while_an_episode_is_unclosed(root: Path, process: subprocess.Popen, timeout: float = 120) -> None:
    """SIGKILL the recorder at a moment info.json counts episodes that are only in a footer-less (open)
    data file. The recorder is frozen (SIGSTOP) while the files are read, so the check and the kill see
    the same state: a plain kill after a wait can land just after a close, with nothing to lose."""
    deadline = time.time() + timeout
    while time.time() < deadline and process.poll() is None:
        process.send_signal(signal.SIGSTOP)
        files = sorted((root / "data").rglob("*.parquet"))
        closed = [f for f in files if f.read_bytes()[-4:] == b"PAR1"]
        try:
            counted = json.loads((root / "meta" / "info.json").read_text())["total_episodes"]
        except (OSError, ValueError, KeyError):  # caught mid-write
            counted = 0
        in_closed = sum(len(set(pq_column(f, "episode_index"))) for f in closed)
        if len(closed) < len(files) and counted > in_closed:
            process.kill()
            process.communicate(timeout=60)
            return
        process.send_signal(signal.SIGCONT)
        time.sleep(0.05)
    raise AssertionError("the recorder never had a counted episode in an open data file")


def data_file(root: Path, index: int) -> Path:
    return root / "data" / "chunk-000" / f"file-{index:03d}.parquet"


def assert_complete(root: Path, total: int, tmp_path: Path) -> None:
    """The dataset holds episodes 0..total-1, every frame loads, and each equals its uninterrupted recording."""
    dataset = load(root)
    ids = record.recorded_episode_ids(root)
    assert sorted(ids) == list(range(total)) and len(ids) == dataset.meta.total_episodes
    assert len(dataset) == dataset.meta.total_frames == len(dataset.hf_dataset)
    assert [int(dataset[i]["index"]) for i in (0, len(dataset) - 1)] == [0, len(dataset) - 1]
    fresh = tmp_path / "fresh"
    plato_record.main(["--world", "block2d", "--episodes", str(total), "--root", str(fresh), "--repo-id", "local/play"])
    reference = load(fresh)
    expected = episode_arrays(reference, F.OBS_ENV_STATE)
    for episode_id, x in zip(ids, episode_arrays(dataset, F.OBS_ENV_STATE), strict=True):
        np.testing.assert_array_equal(x, expected[episode_id])
    for key in (F.OBS_STATE, F.ACTION):
        np.testing.assert_allclose(dataset.meta.stats[key]["mean"], reference.meta.stats[key]["mean"], rtol=1e-6)
        assert dataset.meta.stats[key]["count"] == reference.meta.stats[key]["count"]


@pytest.mark.slow  # default suite under 15 minutes on 2 cores; `make test-all` runs it
def test_sigterm_stops_like_ctrl_c_and_resume_completes(tmp_path):
    """SIGTERM's default action killed the recorder outright: footer-less parquet files, nothing loadable."""
    root = tmp_path / "play"
    process = start_recording(root, "--episodes", "100000")
    wait_for(data_file(root, 0), process)
    time.sleep(1.0)
    process.send_signal(signal.SIGTERM)
    output, _ = process.communicate(timeout=120)
    assert process.returncode == 128 + signal.SIGTERM, output[-3000:]
    assert "Interrupted by SIGTERM" in output and "--resume" in output
    kept = load(root).meta.total_episodes
    assert kept >= 1
    plato_record.main(
        ["--world", "block2d", "--episodes", str(kept + 2), "--root", str(root), "--repo-id", "local/play", "--resume"]
    )
    assert_complete(root, kept + 2, tmp_path)


@pytest.mark.slow  # default suite under 15 minutes on 2 cores; `make test-all` runs it
def test_sigkill_loses_only_the_unclosed_episodes_and_resume_repairs_the_tail(tmp_path, capsys):
    """A SIGKILL used to leave info.json counting episodes in footer-less files; --resume failed (ArrowInvalid)."""
    root = tmp_path / "play"
    process = start_recording(root, "--episodes", "100000", "--close-every", "1")
    wait_for(data_file(root, 2), process)  # two closes done
    kill_while_an_episode_is_unclosed(root, process)
    counted = json.loads((root / "meta" / "info.json").read_text())["total_episodes"]
    with pytest.raises(Exception):  # noqa: B017  (pyarrow's ArrowInvalid: "Parquet magic bytes not found")
        load(root)
    closed = sum(pq_rows(data_file(root, i)) for i in (0, 1))

    total = counted + 2
    plato_record.main(
        ["--world", "block2d", "--episodes", str(total), "--root", str(root), "--repo-id", "local/play", "--resume"]
    )
    output = capsys.readouterr().out
    assert "Repaired" in output and "dropped episode" in output and "file-002.parquet" in output
    kept = int(output.split("kept ")[1].split(" episodes")[0])
    assert 1 <= kept < counted and sum(pq_rows(data_file(root, i)) for i in (0, 1)) == closed
    assert_complete(root, total, tmp_path)


def test_repair_trims_data_rows_whose_episode_metadata_was_lost(tmp_path):
    """A data file can be closed (size cap) while the episodes' metadata rows are still buffered:
    the repair keeps the episodes with a row and cuts the data file and the totals to them."""
    import pyarrow.parquet as pq

    from plato_lerobot.datasets.repair import repair_tail

    root = tmp_path / "play"
    plato_record.main(["--world", "block2d", "--episodes", "4", "--root", str(root), "--repo-id", "local/play"])
    episodes_file = root / "meta" / "episodes" / "chunk-000" / "file-000.parquet"
    rows = pq.read_table(episodes_file)
    pq.write_table(rows.slice(0, 2), episodes_file)  # the rows of episodes 2 and 3 never reached the disk
    keep_frames = sum(rows["length"].to_pylist()[:2])

    repair = repair_tail(root)
    assert (repair.kept_episodes, repair.dropped_episodes) == (2, 2)
    assert repair.trimmed_files == ["data/chunk-000/file-000.parquet"]
    assert pq_rows(data_file(root, 0)) == keep_frames
    record.truncate_episode_ids(root, repair.kept_episodes)
    dataset = load(root)
    assert len(dataset) == dataset.meta.total_frames == keep_frames and record.recorded_episode_ids(root) == [0, 1]
    assert int(dataset.meta.stats[F.ACTION]["count"][0]) == keep_frames
    assert not repair_tail(root).changed  # a repaired dataset is intact


def pq_rows(path: Path) -> int:
    import pyarrow.parquet as pq

    return pq.read_metadata(path).num_rows


def pq_column(path: Path, name: str) -> list:
    import pyarrow.parquet as pq

    return pq.read_table(path, columns=[name]).column(name).to_pylist()


def worker_pids(parent: int) -> list[int]:
    """The recorder's multiprocessing workers (not its resource tracker)."""
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            cmdline = (stat.parent / "cmdline").read_bytes()
        except OSError:
            continue
        if int(fields[1]) == parent and b"spawn_main" in cmdline:
            pids.append(int(stat.parent.name))
    return pids


def running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"  # a zombie has exited; its new parent may not reap it


@pytest.mark.slow  # ~60 s: two worker start-ups, a merge and a reference recording
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_stop_when_their_parent_is_killed_and_resume_merges_their_shards(tmp_path, capsys):
    root = tmp_path / "play"
    process = start_recording(root, "--episodes", "100000", "--workers", "2", start_new_session=True)
    shards = tmp_path / "play.shards"
    for w in range(2):
        wait_for(shards / f"shard-{w}" / "data" / "chunk-000" / "file-000.parquet", process, timeout=180)
    workers = worker_pids(process.pid)
    assert len(workers) == 2, workers
    process.kill()  # no chance to forward anything
    process.communicate(timeout=60)
    deadline = time.time() + 60
    while any(running(pid) for pid in workers) and time.time() < deadline:
        time.sleep(0.2)
    assert not any(running(pid) for pid in workers), "workers kept recording as orphans"
    ids = sorted(i for w in range(2) for i in record.recorded_episode_ids(shards / f"shard-{w}"))
    assert len(ids) >= 2 and not root.exists()  # the parent died before merging

    total = max(ids) + 2
    plato_record.main(
        ["--world", "block2d", "--episodes", str(total), "--root", str(root), "--repo-id", "local/play", "--resume"]
    )
    assert "Merged the finished episodes of 2 leftover shard(s)" in capsys.readouterr().out
    assert not shards.exists()
    assert_complete(root, total, tmp_path)


def record_ids(root: Path, ids: list[int], seed: int = 0) -> None:
    """Record exactly the episodes ``ids`` (as one worker of a parallel recording does)."""
    record.record_shard(
        world="block2d",
        source="scripted",
        repo_id="local/play",
        root=root,
        episode_ids=ids,
        seed=seed,
        frame_budget=None,
        video=False,
        resume=False,
        max_episode_steps=2000,
        progress=False,
    )


def test_episode_ids_survive_lerobots_merge_and_resume_records_only_the_missing_ones(tmp_path):
    """LeRobot's merge copies meta/episodes columns (not our ids file): the ids live in those columns."""
    from lerobot.datasets.dataset_tools import merge_datasets

    record_ids(tmp_path / "a", [0, 1])
    record_ids(tmp_path / "b", [3, 2])
    merged = tmp_path / "merged"
    merge_datasets([load(tmp_path / "a"), load(tmp_path / "b")], output_repo_id="local/play", output_dir=merged)
    assert not (merged / record.EPISODE_IDS_FILE).exists()
    assert record.recorded_episode_ids(merged) == [0, 1, 3, 2]
    plato_record.main(
        ["--world", "block2d", "--episodes", "6", "--root", str(merged), "--repo-id", "local/play", "--resume"]
    )
    assert record.recorded_episode_ids(merged) == [0, 1, 3, 2, 4, 5]
    assert load(merged).meta.total_episodes == 6


def resume_refusal(root: Path, *extra: str) -> str:
    before = json.loads((root / "meta" / "info.json").read_text())["total_episodes"]
    with pytest.raises(SystemExit, match="^plato-record: error: ") as error:
        plato_record.main(
            [
                "--world",
                "block2d",
                "--episodes",
                "6",
                "--root",
                str(root),
                "--repo-id",
                "local/play",
                "--resume",
                *extra,
            ]
        )
    assert json.loads((root / "meta" / "info.json").read_text())["total_episodes"] == before, "nothing recorded"
    return str(error.value)


def test_resume_after_lerobots_delete_is_refused_instead_of_recording_seeds_again(tmp_path):
    """LeRobot's delete drops our ids (file and columns); --resume then counted 0..n-1 and played seed n-1 again."""
    from lerobot.datasets.dataset_tools import delete_episodes

    root, edited = tmp_path / "play", tmp_path / "edited"
    plato_record.main(["--world", "block2d", "--episodes", "4", "--root", str(root), "--repo-id", "local/play"])
    delete_episodes(load(root), [1], output_dir=edited, repo_id="local/play")
    assert "no plato episode ids" in resume_refusal(edited) and "merge" in resume_refusal(edited)

    (edited / record.EPISODE_IDS_FILE).write_bytes((root / record.EPISODE_IDS_FILE).read_bytes())  # a stale copy
    assert "lists 4 episode ids but meta/info.json counts 3" in resume_refusal(edited)


def test_resume_with_another_seed_is_refused(tmp_path):
    root = tmp_path / "play"
    plato_record.main(
        ["--world", "block2d", "--episodes", "2", "--root", str(root), "--repo-id", "local/play", "--seed", "5"]
    )
    message = resume_refusal(root, "--seed", "6")
    assert "recorded with --seed 5" in message and "Rerun with --seed 5" in message
    plato_record.main(
        [
            "--world",
            "block2d",
            "--episodes",
            "3",
            "--root",
            str(root),
            "--repo-id",
            "local/play",
            "--seed",
            "5",
            "--resume",
        ]
    )
    assert record.recorded_episode_ids(root) == [0, 1, 2]


def record_with(saver_of, root: Path, episodes: int) -> None:
    """Record scripted Block2D episodes, saving each with ``saver_of(dataset)``."""
    env = record_sources.make_world("block2d")
    dataset = record.open_dataset("local/play", root, "block2d", env, video=False, resume=False)
    saver = saver_of(dataset)
    for episode in range(episodes):
        player = record_sources.make_player("scripted", "block2d", env, np.random.default_rng([0, episode]))
        record.record_episode(env, player, dataset, episode, video=False, max_steps=2000)
        saver.save_episode()
    saver.finalize()


def test_fast_writer_writes_what_lerobots_save_episode_writes(tmp_path):
    import pyarrow.parquet as pq

    ours, theirs = tmp_path / "ours", tmp_path / "lerobot"
    record_with(ImagelessEpisodeWriter, ours, 4)
    record_with(lambda dataset: dataset, theirs, 4)  # LeRobot's own save_episode

    def tables(root):
        data = pq.read_table(root / "data/chunk-000/file-000.parquet")
        episodes = pq.read_table(root / "meta/episodes/chunk-000/file-000.parquet")
        tasks = LeRobotDatasetMetadata("local/play", root=root).tasks
        names = tasks.index[np.argsort(tasks["task_index"].to_numpy())]
        return data, episodes, names[data["task_index"].to_numpy()].tolist()

    (data_a, eps_a, tasks_a), (data_b, eps_b, tasks_b) = tables(ours), tables(theirs)
    assert data_a.schema.equals(data_b.schema) and eps_a.schema.equals(eps_b.schema)
    hf_info = lambda table: json.loads(table.schema.metadata[b"huggingface"])["info"]  # noqa: E731  (LeRobot's also holds a random map fingerprint)
    assert hf_info(data_a) == hf_info(data_b)
    assert data_a.num_rows == data_b.num_rows > 400
    assert tasks_a == tasks_b  # task indices are numbered by first appearance (LeRobot: set order)
    differing = lambda a, b: [c for c in a.column_names if "task" not in c and not a[c].equals(b[c])]  # noqa: E731
    assert differing(data_a, data_b) == [] and differing(eps_a, eps_b) == []
    info = lambda root: json.loads((root / "meta/info.json").read_text())  # noqa: E731
    stats = lambda root: {  # noqa: E731
        k: v for k, v in json.loads((root / "meta/stats.json").read_text()).items() if k != "task_index"
    }
    assert info(ours) == info(theirs) and stats(ours) == stats(theirs)


def test_fast_writer_starts_new_data_files_as_lerobot_does(tmp_path):
    """Size-capped data files, and a fresh file when a recording resumes; LeRobot reads all of it."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    env = record_sources.make_world("block2d")
    rng = np.random.default_rng(0)
    create = {
        "fps": F.FPS,
        "features": record_sources.dataset_features(env, video=False),
        "robot_type": "block2d",
        "use_videos": False,
        "data_files_size_in_mb": 1,
    }
    root, written = tmp_path / "play", []

    def add_episodes(dataset, count, length=2500):
        writer = episode_writer(dataset)
        for _ in range(count):
            episode = rng.normal(size=(length, 16)).astype(np.float32)  # incompressible: ~1 MB per 5 episodes
            for row in episode:
                dataset.add_frame(
                    {
                        F.OBS_STATE: row[:5],
                        F.OBS_ENV_STATE: row[5:13],
                        F.ACTION: row[13:],
                        F.CONTACT: np.array([row[0] > 0]),
                        F.TASK: "push_left",
                    }
                )
            writer.save_episode()
            written.append(episode)
        writer.finalize()

    add_episodes(LeRobotDataset.create("local/play", root=root, **create), 8)
    add_episodes(LeRobotDataset.resume("local/play", root=root), 2)
    files = sorted(p.relative_to(root).as_posix() for p in (root / "data").rglob("*.parquet"))
    assert len(files) >= 3, files  # at least one size rollover, then a new file for the resumed part
    meta = LeRobotDatasetMetadata("local/play", root=root)
    last = meta.episodes[-1]
    assert (last["data/chunk_index"], last["data/file_index"]) != (
        meta.episodes[7]["data/chunk_index"],
        meta.episodes[7]["data/file_index"],
    )
    dataset = load(root)
    assert len(dataset) == meta.total_frames == 10 * 2500
    for e, episode in enumerate(written):
        start = meta.episodes[e]["dataset_from_index"]
        np.testing.assert_array_equal(dataset[start + 7][F.ACTION].numpy(), episode[7, 13:])
        assert dataset[start + 7]["episode_index"] == e and dataset[start + 7]["frame_index"] == 7


def test_fast_writer_refuses_camera_datasets(tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    features = {"observation.image": {"dtype": "video", "shape": (8, 8, 3), "names": ["height", "width", "channels"]}}
    dataset = LeRobotDataset.create("local/cam", fps=10, features=features, root=tmp_path / "cam", use_videos=True)
    assert episode_writer(dataset) is dataset  # LeRobot's own save_episode encodes the video
    with pytest.raises(ValueError, match="save_episode"):
        ImagelessEpisodeWriter(dataset)
    dataset.finalize()


def test_keyboard_recording_headless(tmp_path):
    root = tmp_path / "human"
    plato_record.main(
        [
            "--world",
            "block2d",
            "--source",
            "keyboard",
            "--episodes",
            "1",
            "--max-episode-steps",
            "5",
            "--root",
            str(root),
            "--repo-id",
            "local/human",
        ]
    )
    dataset = load(root, "local/human")
    assert dataset.meta.total_frames == 5 and dataset[0][F.TASK] == "keyboard_play"


def test_bad_arguments_get_clear_errors(tmp_path, monkeypatch):
    with pytest.raises(SystemExit):
        plato_record.parse_args(["--world", "block9d", "--root", str(tmp_path), "--repo-id", "local/x"])
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "notes.txt").write_text("mine")
    with pytest.raises(SystemExit, match="not a LeRobotDataset"):
        plato_record.main(
            ["--world", "block2d", "--episodes", "1", "--root", str(tmp_path / "junk"), "--repo-id", "local/x"]
        )
    assert (tmp_path / "junk" / "notes.txt").read_text() == "mine"
    # The command itself: one line naming the cause and the fix, no traceback.
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "plato_lerobot.scripts.plato_record",
            "--world",
            "block2d",
            "--episodes",
            "1",
            "--root",
            str(tmp_path / "junk"),
            "--repo-id",
            "local/x",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 1 and "Traceback" not in result.stderr, result.stderr
    assert result.stderr.strip().splitlines()[-1].startswith("plato-record: error: "), result.stderr
    assert "choose an empty or new --root" in result.stderr


def test_push_to_hub_without_token_fails_before_recording(tmp_path, monkeypatch):
    monkeypatch.setenv("HF_HUB_OFFLINE", "0")
    monkeypatch.setenv("HF_HOME", str(tmp_path / "hf_home"))  # no stored token
    monkeypatch.delenv("HF_TOKEN", raising=False)
    root = tmp_path / "play"
    with pytest.raises(SystemExit, match="^plato-record: error: .*hf auth login"):
        plato_record.main(
            ["--world", "block2d", "--episodes", "1", "--root", str(root), "--repo-id", "me/play", "--push-to-hub"]
        )
    assert not root.exists(), "nothing should be recorded when the push cannot happen"


@contextlib.contextmanager
def hub_stub():
    """A local HTTP endpoint standing in for the Hub: records requests, accepts only repo creation."""
    requests: list[tuple[str, str, str, bytes]] = []

    class Handler(http.server.BaseHTTPRequestHandler):
        def _handle(self):
            body = self.rfile.read(int(self.headers.get("Content-Length") or 0))
            requests.append((self.command, self.path, self.headers.get("Authorization", ""), body))
            created = self.path.startswith("/api/repos/create")
            payload = json.dumps(
                {"url": "http://127.0.0.1/datasets/me/play", "name": "me/play"} if created else {"error": "stub"}
            )
            self.send_response(200 if created else 500)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(payload)))
            self.end_headers()
            self.wfile.write(payload.encode())

        do_GET = do_POST = do_PUT = do_HEAD = _handle  # noqa: N815  (http.server's handler names)

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_port}", requests
    finally:
        server.shutdown()


def test_push_to_hub_goes_through_lerobots_push(tmp_path, monkeypatch):
    """The Hub is unreachable here: LeRobot's real push runs against a local stub endpoint."""
    root = tmp_path / "play"
    with hub_stub() as (endpoint, requests):
        env = dict(os.environ, HF_HUB_OFFLINE="0", HF_ENDPOINT=endpoint, HF_TOKEN="hf_test_token")
        result = subprocess.run(
            [
                sys.executable,
                "-m",
                "plato_lerobot.scripts.plato_record",
                "--world",
                "block2d",
                "--episodes",
                "1",
                "--root",
                str(root),
                "--repo-id",
                "me/play",
                "--push-to-hub",
            ],
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )
    creates = [
        (auth, json.loads(body)) for method, path, auth, body in requests if path.startswith("/api/repos/create")
    ]
    assert creates, (requests, result.stderr[-2000:])
    auth, payload = creates[0]
    assert auth == "Bearer hf_test_token" and payload["name"] == "play" and payload["type"] == "dataset"
    create_at = next(i for i, r in enumerate(requests) if r[1].startswith("/api/repos/create"))
    assert len(requests) > create_at + 1, "LeRobot's upload should follow the repo creation"
    assert result.returncode != 0  # the stub refuses the upload itself...
    assert load(root, "me/play").meta.total_episodes == 1  # ...and the recording is kept


@pytest.mark.parametrize("world, steps", [("block2d", 12), ("block3d_flat", 4)])
def test_video_recording_stores_rendered_frames(tmp_path, world, steps):
    """``--video`` sizes its feature from ``render()`` before the first reset; that used to fail."""
    root = tmp_path / "video"
    plato_record.main(
        [
            "--world",
            world,
            "--episodes",
            "1",
            "--max-episode-steps",
            str(steps),
            "--video",
            "--root",
            str(root),
            "--repo-id",
            "local/video",
        ]
    )
    dataset = load(root, "local/video")
    size = record_sources.VIDEO_SIZE
    assert dataset.meta.video_keys == [record_sources.VIDEO_KEY]
    assert tuple(dataset.meta.features[record_sources.VIDEO_KEY]["shape"]) == (size, size, 3)
    assert dataset.meta.total_frames == steps and list(root.glob("videos/**/*.mp4"))
    frame = dataset[steps // 2][record_sources.VIDEO_KEY]
    assert frame.shape == (3, size, size) and frame.std() > 0.02, "a rendered scene, not a blank frame"


@pytest.mark.parametrize(
    "budget",
    [["--hours", "0"], ["--hours", "-1"], ["--hours", "1e-9"], ["--episodes", "1", "--max-episode-steps", "0"]],
)
def test_a_budget_of_nothing_is_refused_before_anything_is_created(tmp_path, capsys, budget):
    root = tmp_path / "play"
    with pytest.raises(SystemExit) as error:
        plato_record.main(["--world", "block2d", *budget, "--root", str(root), "--repo-id", "local/play"])
    assert error.value.code == 2
    message = capsys.readouterr().err
    assert budget[-2] in message and "OfflineMode" not in message
    assert not root.exists()


def test_an_existing_empty_root_is_recorded_into(tmp_path):
    root = tmp_path / "play"
    root.mkdir()  # "choose an empty or new --root" says the refusal of a non-empty one
    plato_record.main(["--world", "block2d", "--episodes", "1", "--root", str(root), "--repo-id", "local/play"])
    assert load(root).meta.total_episodes == 1


def test_ctrl_c_before_the_first_episode_leaves_no_empty_dataset(tmp_path):
    """Keyboard play runs in real time, so its first episode is still going when Ctrl-C comes."""
    root = tmp_path / "human"
    command = [
        sys.executable,
        "-m",
        "plato_lerobot.scripts.plato_record",
        "--world",
        "block2d",
        "--source",
        "keyboard",
        "--episodes",
        "1",
        "--max-episode-steps",
        "100000",
        "--root",
        str(root),
        "--repo-id",
        "local/human",
    ]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.time() + 120
    while not (root / "meta" / "info.json").exists() and time.time() < deadline and process.poll() is None:
        time.sleep(0.2)
    time.sleep(1.0)  # inside the first episode
    process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=120)
    assert process.returncode == 130, output[-3000:]
    assert "Nothing was recorded: interrupted before the first episode finished" in output
    assert not root.exists(), "an episode-less dataset cannot be loaded and would block the next run"


def test_a_second_writer_is_refused_while_a_recording_runs_and_loses_nothing(tmp_path):
    """A second ``--resume`` 2 s into a live recording "repaired" its open files: 39 episodes deleted."""
    root = tmp_path / "play"
    process = start_recording(root, "--episodes", "12", "--close-every", "1")
    wait_for(data_file(root, 0), process)
    with pytest.raises(SystemExit, match=rf"^plato-record: error: .*PID {process.pid}\b.*Ctrl-C keeps") as refused:
        plato_record.main(
            ["--world", "block2d", "--episodes", "12", "--root", str(root), "--repo-id", "local/play", "--resume"]
        )
    assert str(root) in str(refused.value)
    output, _ = process.communicate(timeout=300)
    assert process.returncode == 0, output[-3000:]
    assert record.recorded_episode_ids(root) == list(range(12)) and load(root).meta.total_episodes == 12
    assert not lock_path(root).exists(), "the lock file is removed when its writer ends"


def test_a_stale_lock_file_from_a_killed_writer_does_not_block_resume(tmp_path):
    root = tmp_path / "play"
    plato_record.main(["--world", "block2d", "--episodes", "1", "--root", str(root), "--repo-id", "local/play"])
    lock_path(root).write_text("999999\n")  # what a SIGKILL leaves: the file, but no holder of the flock
    plato_record.main(
        ["--world", "block2d", "--episodes", "2", "--root", str(root), "--repo-id", "local/play", "--resume"]
    )
    assert record.recorded_episode_ids(root) == [0, 1]


@pytest.mark.parametrize(
    "other, flag",
    [
        (["--action-labels", "carrot"], "--action-labels: recorded 'phase', now 'carrot'"),
        (["--source", "goal-demos"], "--source: recorded 'scripted', now 'goal-demos'"),
        (["--kind-weights", "tip=8"], "--kind-weights: recorded {}, now {'tip': 8.0}"),
    ],
)
def test_resume_with_other_recording_settings_is_refused(tmp_path, other, flag):
    root = tmp_path / "play"
    plato_record.main(["--world", "block2d", "--episodes", "1", "--root", str(root), "--repo-id", "local/play"])
    assert json.loads((root / "meta" / "plato_recording.json").read_text())["action_labels"] == "phase"
    with pytest.raises(SystemExit, match="other settings") as refused:
        plato_record.main(
            [
                "--world",
                "block2d",
                "--episodes",
                "2",
                "--root",
                str(root),
                "--repo-id",
                "local/play",
                "--resume",
                *other,
            ]
        )
    assert flag in str(refused.value) and "new --root" in str(refused.value)
    assert record.recorded_episode_ids(root) == [0], "nothing recorded"


def test_kind_weights_are_kept_named_on_the_card_and_held_to_on_resume(tmp_path):
    root = tmp_path / "play"
    args = ["--world", "block2d", "--episodes", "2", "--root", str(root), "--repo-id", "local/play"]
    plato_record.main([*args, "--kind-weights", "tip=8"])
    assert json.loads((root / "meta" / "plato_recording.json").read_text())["kind_weights"] == {"tip": 8.0}
    assert "**primitive kind weights:** tip x8" in (root / "README.md").read_text()
    with pytest.raises(SystemExit, match=r"--kind-weights: recorded \{'tip': 8.0\}, now \{\}"):
        plato_record.main([*args[:3], "3", *args[4:], "--resume"])
    assert record.recorded_episode_ids(root) == [0, 1], "nothing recorded"


@pytest.mark.parametrize(
    "weights, message",
    [
        (
            ["tp=8"],
            "Unknown primitive kind(s) ['tp'] for 'block2d'; its kinds are ['push', 'pull', 'tip', 'side_rotate']",
        ),
        (["tip=0"], "Kind weights must be positive finite numbers, got {'tip': 0.0}"),
        (["tip=nan"], "Kind weights must be positive finite numbers"),
        (["tip"], "expected KIND=WEIGHT (e.g. tip=8), got 'tip'"),
    ],
)
def test_bad_kind_weights_are_refused_before_recording(tmp_path, capsys, weights, message):
    root = tmp_path / "play"
    with pytest.raises(SystemExit):
        plato_record.parse_args(
            ["--world", "block2d", "--root", str(root), "--repo-id", "local/x", "--kind-weights", *weights]
        )
    assert message in capsys.readouterr().err and not root.exists()


def test_kind_weights_are_refused_where_the_world_has_its_own_weights(capsys):
    with pytest.raises(SystemExit):
        plato_record.parse_args(
            ["--world", "mug3d_platforms", "--root", "r", "--repo-id", "local/x", "--kind-weights", "lift=2"]
        )
    assert "draws its primitives by the released weights of its own library" in capsys.readouterr().err


@pytest.mark.slow  # default suite under 15 minutes on 2 cores; `make test-all` runs it
def test_workers_keep_the_recording_settings_through_the_merge(tmp_path):
    root = tmp_path / "play"
    plato_record.main(
        ["--world", "block2d", "--episodes", "2", "--workers", "2", "--root", str(root), "--repo-id", "local/play"]
    )
    assert json.loads((root / "meta" / "plato_recording.json").read_text()) == {
        "world": "block2d",
        "source": "scripted",
        "action_labels": "phase",
        "yaw_range": None,
        "video": False,
        "fps": F.FPS,
        "kind_weights": {},
    }


@pytest.mark.parametrize("repo_id", ["../escape", "bad id/with space", "a/b/c"])
def test_repo_ids_follow_the_hubs_rules(tmp_path, repo_id, capsys):
    """``../escape`` was accepted: LeRobot keeps a dataset at HF_LEROBOT_HOME/<repo id>, outside it then."""
    with pytest.raises(SystemExit):
        plato_record.parse_args(["--world", "block2d", "--root", str(tmp_path / "r"), "--repo-id", repo_id])
    assert "is not a Hub repo id: use namespace/name" in capsys.readouterr().err


def test_infinite_hours_and_too_many_workers(tmp_path, capsys):
    with pytest.raises(SystemExit):
        plato_record.parse_args(
            ["--world", "block2d", "--root", str(tmp_path / "r"), "--repo-id", "local/r", "--hours", "inf"]
        )
    assert "--hours must be a finite number" in capsys.readouterr().err
    args = plato_record.parse_args(
        [
            "--world",
            "block2d",
            "--root",
            str(tmp_path / "r"),
            "--repo-id",
            "local/r",
            "--episodes",
            "2",
            "--workers",
            "64",
        ]
    )
    expected = min(2, len(os.sched_getaffinity(0)))
    assert args.workers == expected and f"--workers 64 clamped to {expected}" in capsys.readouterr().out


@pytest.mark.slow  # ~15 s: records until the file-size limit, then resumes
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="ulimit -f")
def test_a_full_disk_names_resume_and_keeps_the_closed_episodes(tmp_path):
    """A file-size limit (as a full disk) ended in a raw ``OSError [Errno 27]`` with no word of --resume."""
    root = tmp_path / "play"
    command = " ".join(
        [
            sys.executable,
            "-m",
            "plato_lerobot.scripts.plato_record",
            "--world",
            "block2d",
            "--root",
            str(root),
            "--repo-id",
            "local/play",
            "--episodes",
            "400",
            "--close-every",
            "1",
        ]
    )
    done = subprocess.run(["bash", "-c", f"ulimit -f 128 && {command}"], capture_output=True, text=True, timeout=600)
    assert done.returncode != 0
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith("plato-record: ") and "File too large" in last and "--resume" in last, done.stderr[-3000:]
    assert "--close-every 1 s" in last
    plato_record.main(
        ["--world", "block2d", "--root", str(root), "--repo-id", "local/play", "--episodes", "3", "--resume"]
    )
    ids = record.recorded_episode_ids(root)
    assert len(ids) >= 3 and sorted(ids) == list(range(len(ids))) and load(root).meta.total_episodes == len(ids)
