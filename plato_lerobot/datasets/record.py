"""``plato-record``: play (scripted or keyboard) in a world, written as a LeRobotDataset v3.

    plato-record --world block2d --episodes 20 --root DIR --repo-id local/name --seed 0

Every frame holds the features of the data contract (README.md, 'Data contract'):
``observation.state``, ``observation.environment_state``, ``action`` (the waypoint), ``contact``
(raw interaction bit) and the primitive's name as LeRobot's ``task``; ``--video`` adds the rendered
frames as ``observation.image``.

Nothing recorded is lost: episodes are saved one by one and the dataset is finalised in a
``finally`` block, so Ctrl-C, SIGTERM or a crash leaves a loadable dataset with every finished
episode (only the episodes in progress are dropped), and ``--resume`` continues it. The files are
also closed every ``--close-every`` seconds, so a SIGKILL or a full disk loses at most the episodes
since the last close; ``--resume`` repairs such a tail first (``repair.py``). Episode ``i`` is
always played with seed ``seed + i`` and ``meta/plato_episode_ids.json`` lists the ids a dataset
holds, so a resumed or parallel (``--workers``) recording holds the same episodes as an
uninterrupted one. Workers record shards that LeRobot's own ``aggregate_datasets`` merges, also
after Ctrl-C.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import math
import multiprocessing as mp
import os
import queue as queue_lib
import shutil
import signal
import threading
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from plato_lerobot import features as F
from plato_lerobot.datasets import episode_ids
from plato_lerobot.datasets.cards import write_card
from plato_lerobot.datasets.ffmpeg import note_missing_ffmpeg, quiet_missing_ffmpeg
from plato_lerobot.datasets.hub import HubUnreachableError, repo_id as hub_repo_id, require_hub_token
from plato_lerobot.datasets.lock import DatasetLockedError, writer_lock
from plato_lerobot.datasets.recording_settings import (
    RecordingSettingsError,
    check_resume,
    read_settings,
    recording_settings,
    write_settings,
)
from plato_lerobot.lifetime import follow_parent_from_env, stop_with_parent
from plato_lerobot.play.keyboard_player import NoDisplayError, require_display
from plato_lerobot.worlds import WORLDS  # importing the package registers the gym ids

VIDEO_KEY = "observation.image"
VIDEO_SIZE = 96  # px of --video frames
KEYBOARD_VIEW_SIZE = 400  # px of the window keyboard play is shown in
SHARDS_DIR = ".shards"
EPISODE_IDS_FILE = episode_ids.IDS_FILE  # episode i of the recording played seed + i


@dataclass
class RecordingStats:
    """What a recording produced; summed over workers."""

    episodes: int = 0
    frames: int = 0
    interactions: int = 0  # raw contact runs (rising edges of ``contact``)
    primitives: Counter = field(default_factory=Counter)
    seconds: float = 0.0
    stop_signal: int | None = None  # SIGINT (Ctrl-C) or SIGTERM stopped it; everything saved before is kept

    @property
    def interrupted(self) -> bool:
        return self.stop_signal is not None

    def add(self, other: RecordingStats) -> None:
        self.episodes += other.episodes
        self.frames += other.frames
        self.interactions += other.interactions
        self.primitives.update(other.primitives)
        self.stop_signal = self.stop_signal or other.stop_signal


def recorded_episode_ids(root: Path) -> list[int]:
    """The episode ids the dataset at ``root`` holds, in its order ([] if there is none).

    Raises ``EpisodeIdsError`` (naming the reason) when the dataset has episodes but its ids are
    missing or do not match them, e.g. after LeRobot's delete or split.
    """
    return episode_ids.recorded(root).ids


def write_episode_ids(root: Path, ids: list[int], seed: int | None) -> None:
    episode_ids.write_ids_file(root, ids, seed)


def episodes_to_record(root: Path, resume: bool, episodes: int | None) -> Sequence[int]:
    """Ids still to play: those of ``0..episodes-1`` not in the dataset yet; for ``--hours``, all after them."""
    done = set(recorded_episode_ids(root)) if resume else set()
    if episodes is None:
        return range(max(done, default=-1) + 1, 10**9)
    return [i for i in range(episodes) if i not in done]


def make_world(
    world: str, video: bool = False, keyboard: bool = False, task: str | None = None, world_kwargs: dict | None = None
) -> gym.Env:
    """The world to record in, rendering only when something looks at the frames.

    Keyboard play shows them in a 400 px window (as ``plato-teleop``; with ``--video`` that is also the
    stored size), ``--video`` alone stores 96 px frames; otherwise nothing is drawn, which makes the 3D
    worlds' resets twice as fast. ``world_kwargs``: the world's own constructor arguments
    (``yaw_range`` of Mug3D-Platforms).
    """
    if world not in WORLDS:
        raise ValueError(f"Unknown world {world!r}; choose one of {sorted(WORLDS)}.")
    if keyboard or video:
        kwargs = {"render_mode": "rgb_array", "render_size": KEYBOARD_VIEW_SIZE if keyboard else VIDEO_SIZE}
    else:
        kwargs = {"render_mode": None}
    if task is not None:
        kwargs["task"] = task
    return gym.make(WORLDS[world].gym_id, disable_env_checker=True, **kwargs, **(world_kwargs or {})).unwrapped


def dataset_features(env: gym.Env, video: bool) -> dict:
    """LeRobot features of a raw play dataset, named after the world's state layout."""
    features = {
        F.OBS_STATE: F.vector_feature(env.AGENT_POS_NAMES),
        F.OBS_ENV_STATE: F.vector_feature(env.ENVIRONMENT_STATE_NAMES),
        F.ACTION: F.vector_feature(env.ACTION_NAMES),
        F.CONTACT: F.scalar_feature("bool"),
    }
    if video:
        image = env.render()
        features[VIDEO_KEY] = {"dtype": "video", "shape": image.shape, "names": ["height", "width", "channels"]}
    return features


class GoalDemoReplay:
    """Replays the goal demo of a task episode: the oracle data of the evaluation's own goals.

    The world (in task mode) draws a start, makes the goal with one scripted primitive and keeps
    its waypoints in ``goal_demo``; replaying them from the restored start reaches the goal.
    Training on such episodes separates what play data lacks from what a model cannot learn.
    """

    def __init__(self, env: gym.Env):
        self.env, self.remaining = env, []

    @property
    def task(self) -> str:
        return self.env.task

    def reset(self, obs: dict) -> None:
        self.remaining = list(self.env.goal_demo)

    def act(self, obs: dict) -> np.ndarray | None:
        return self.remaining.pop(0) if self.remaining else None


class GoalDemoWorlds:
    """One task-mode world per task; episode ``i`` plays task ``i mod n`` (all tasks, in turn)."""

    def __init__(self, world: str, video: bool, world_kwargs: dict | None = None):
        self.world, self.video, self.world_kwargs = world, video, world_kwargs
        self.tasks = sorted(WORLDS[world].tasks())
        self.envs: dict[str, gym.Env] = {}

    def for_episode(self, episode: int) -> gym.Env:
        task = self.tasks[episode % len(self.tasks)]
        if task not in self.envs:
            self.envs[task] = make_world(self.world, self.video, task=task, world_kwargs=self.world_kwargs)
        return self.envs[task]

    def close(self) -> None:
        for env in self.envs.values():
            env.close()


def make_player(source: str, world: str, env: gym.Env, rng: np.random.Generator, action_labels: str | None = None):
    if source == "goal-demos":
        return GoalDemoReplay(env)
    if source == "scripted":
        from plato_lerobot.play.demonstrator import ScriptedPlay

        return ScriptedPlay(world, rng, action_labels=action_labels)
    from plato_lerobot.play.keyboard import make_keyboard_player

    return make_keyboard_player(world, env)


def open_dataset(repo_id: str, root: Path, world: str, env: gym.Env, video: bool, resume: bool):
    """Create the dataset, or reopen it for appending; refuse to silently mix the two."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    if (root / "meta" / "info.json").exists():
        if not resume:
            raise FileExistsError(
                f"{root} already holds a dataset. Pass --resume to append to it, or choose another --root."
            )
        dataset = LeRobotDataset.resume(repo_id, root=root)
        expected = dataset_features(env, video)
        for key, feature in expected.items():
            if key not in dataset.features or tuple(dataset.features[key]["shape"]) != tuple(feature["shape"]):
                raise RecordingSettingsError(
                    f"Cannot resume {root}: its feature {key!r} does not match this world's "
                    f"{feature}. Record into a new --root."
                )
        return dataset
    if root.exists() and any(root.iterdir()):
        raise FileExistsError(f"{root} exists and is not a LeRobotDataset; choose an empty or new --root.")
    if root.exists():
        root.rmdir()  # empty: LeRobot creates the folder itself and refuses an existing one
    return LeRobotDataset.create(
        repo_id, fps=F.FPS, features=dataset_features(env, video), root=root, robot_type=world, use_videos=video
    )


def never() -> bool:
    return False


def record_episode(
    env, player, dataset, seed: int, video: bool, max_steps: int, stop_requested=never
) -> tuple[int, int, Counter]:
    """Play one episode into the dataset's buffer (until done or ``stop_requested()``); returns
    (frames, contact runs, primitives).

    As in the released data, a frame's ``contact`` is the contact state of its observation.
    """
    obs, info = env.reset(seed=seed)
    player.reset(obs)
    frames, runs, primitives, previous_contact, previous_task = 0, 0, Counter(), False, None
    while frames < max_steps and not stop_requested() and (action := player.act(obs)) is not None:
        task, contact = player.task, bool(info[F.INFO_CONTACT])
        frame = {
            F.OBS_STATE: obs[F.ENV_AGENT_POS],
            F.OBS_ENV_STATE: obs[F.ENV_ENVIRONMENT_STATE],
            F.ACTION: np.asarray(action, np.float32),
            F.CONTACT: np.array([contact], bool),
            F.TASK: task,
        }
        if video:
            frame[VIDEO_KEY] = env.render()
        dataset.add_frame(frame)
        frames += 1
        runs += contact and not previous_contact
        primitives[task] += task != previous_task
        previous_contact, previous_task = contact, task
        obs, _, _, truncated, info = env.step(action)
        if truncated:  # a time limit, or a physics blow-up (info["blowup"]): what came before is kept
            break
    return frames, runs, primitives


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)  # Ctrl-C, and what kill, timeout, systemd and schedulers send


class StopFlag:
    """Callable: whether a stop signal arrived; ``signal`` says which (None: none)."""

    def __init__(self) -> None:
        self.signal: int | None = None

    def __call__(self) -> bool:
        return self.signal is not None

    def set(self, signum: int, _frame=None) -> None:
        self.signal = self.signal or signum


@contextlib.contextmanager
def stop_signals_as_flag():
    """Inside the block, Ctrl-C (SIGINT) and SIGTERM set a flag that the recording loop polls.

    Why not KeyboardInterrupt: raised inside a physics callback (pymunk calls its post-solve
    handler from C) it is printed and swallowed, and the recording went on; and a second signal
    while the dataset is being finalised must not cut its parquet footers. SIGTERM's default
    action kills the process outright, which left footer-less files that LeRobot cannot open;
    handled here it stops the recording exactly as Ctrl-C does. Python delivers signals to the
    main thread only; elsewhere the flag never rises.
    """
    flag = StopFlag()
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return
    previous = {signum: signal.signal(signum, flag.set) for signum in STOP_SIGNALS}
    try:
        yield flag
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


class EpisodeSink:
    """The dataset being recorded into, closed and reopened every ``close_every`` seconds.

    LeRobot writes a data file's and an episodes file's parquet footer only when the file is
    closed, so a process killed outright loses every episode still in open files. Closing them
    at intervals (finalise, then LeRobot's own ``LeRobotDataset.resume``, which starts new files)
    bounds the loss to the episodes of the last ``close_every`` seconds; ``--resume`` repairs the
    rest (``repair.repair_tail``). The episode ids file is written before each close, so after a
    kill it lists at least the closed episodes, in order, and the repair cuts it to them.
    """

    def __init__(
        self,
        repo_id: str,
        root: Path,
        world: str,
        env,
        video: bool,
        resume: bool,
        close_every: float,
        seed: int,
        settings: dict | None = None,
    ):
        from plato_lerobot.datasets.writer import episode_writer

        self.repo_id, self.root, self.close_every, self.seed = repo_id, root, close_every, seed
        self.settings = settings
        self.dataset = open_dataset(repo_id, root, world, env, video, resume)
        self.writer = episode_writer(self.dataset)  # skips LeRobot's row-wise image embed when there are no cameras
        self.ids = recorded_episode_ids(root)
        self.id_columns = not video and episode_ids.carries_id_columns(root)
        self.closed_at = time.monotonic()

    def save_episode(self, episode_id: int) -> None:
        """Save the buffered episode; its id and seed also go into its ``meta/episodes`` row when the
        writer is ours (LeRobot's ``save_episode`` for ``--video`` takes no extra metadata)."""
        if self.id_columns:
            self.writer.save_episode({F.EPISODE_ID_COLUMN: episode_id, F.RECORDING_SEED_COLUMN: self.seed})
        else:
            self.writer.save_episode()
        self.ids.append(episode_id)
        if time.monotonic() - self.closed_at >= self.close_every:
            self.close()
            self.reopen()
            self.closed_at = time.monotonic()  # reopening takes ~0.1 s: count the interval from here

    def close(self) -> None:
        """Drop an unfinished episode, write the ids and settings, close every file (their footers)."""
        if self.dataset.has_pending_frames():
            self.dataset.clear_episode_buffer()  # an unfinished episode is dropped, the finished ones stay
        write_episode_ids(self.root, self.ids, self.seed)
        if self.settings is not None:
            write_settings(self.root, self.settings)
        self.writer.finalize()

    def reopen(self) -> None:
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        from plato_lerobot.datasets.writer import episode_writer

        self.dataset = LeRobotDataset.resume(self.repo_id, root=self.root)
        self.writer = episode_writer(self.dataset)


def record_shard(
    world: str,
    source: str,
    repo_id: str,
    root: Path,
    episode_ids: Sequence[int],
    seed: int,
    frame_budget: int | None,
    video: bool,
    resume: bool,
    max_episode_steps: int,
    action_labels: str | None = None,
    progress: bool = True,
    close_every: float = 60.0,
    world_kwargs: dict | None = None,
    settings: dict | None = None,
) -> RecordingStats:
    """Record ``episode_ids`` (episode i plays with seed ``seed + i``) into the dataset at ``root``.

    Ctrl-C or SIGTERM stops it cleanly: the episode in progress is dropped, the rest is saved and
    the returned stats name the signal. The files are closed every ``close_every`` seconds, so a
    SIGKILL loses at most the episodes since the last close.
    """
    env = make_world(world, video, keyboard=source == "keyboard", world_kwargs=world_kwargs)
    goal_worlds = GoalDemoWorlds(world, video, world_kwargs) if source == "goal-demos" else None
    sink = EpisodeSink(repo_id, root, world, env, video, resume, close_every, seed, settings)
    stats, start = RecordingStats(), time.perf_counter()
    bar = tqdm(
        total=frame_budget or len(episode_ids),
        unit="frame" if frame_budget else "episode",
        disable=not progress,
        desc=f"recording {world} ({source})",
    )
    with stop_signals_as_flag() as stop_requested:
        try:
            for episode in episode_ids:
                if stop_requested() or (frame_budget is not None and stats.frames >= frame_budget):
                    break
                episode_env = goal_worlds.for_episode(episode) if goal_worlds else env
                player = make_player(source, world, episode_env, np.random.default_rng([seed, episode]), action_labels)
                frames, runs, primitives = record_episode(
                    episode_env, player, sink.dataset, seed + episode, video, max_episode_steps, stop_requested
                )
                if stop_requested():
                    break  # the episode in progress is dropped when the sink closes
                if frames == 0:
                    if source == "keyboard" and player.quit:
                        break
                    continue
                sink.save_episode(episode)
                stats.add(RecordingStats(1, frames, runs, primitives))
                bar.update(frames if frame_budget else 1)
                bar.set_postfix(frames=stats.frames, interactions=stats.interactions)
                if source == "keyboard" and player.quit:
                    break
        finally:
            sink.close()
            bar.close()
            env.close()
            if goal_worlds:
                goal_worlds.close()
        stats.stop_signal = stop_requested.signal
    stats.seconds = time.perf_counter() - start
    return stats


def _record_worker(kwargs: dict, queue, parent_pid: int) -> None:
    """Process entry point: record a shard, report its stats (or the error) to the parent."""
    stop_with_parent(parent_pid)
    import datasets

    datasets.disable_progress_bars()
    quiet_missing_ffmpeg()  # a spawned process starts with fresh logging
    try:
        with writer_lock(kwargs["root"]):  # held until this shard's files are closed, even if the parent died
            queue.put(("ok", kwargs["root"], record_shard(progress=False, **kwargs)))
    except BaseException as error:  # noqa: BLE001  (reported to the parent, which decides)
        queue.put(("error", kwargs["root"], repr(error)))


def record_parallel(
    workers: int, root: Path, repo_id: str, episode_ids: Sequence[int], frame_budget, **kwargs
) -> RecordingStats:
    """Record shards in ``workers`` processes, then merge them (and any existing data) with LeRobot.

    Ctrl-C reaches the workers (the terminal signals the whole process group; a signal to this
    process alone is forwarded), each keeps its finished episodes, and the merge still runs.
    """
    shard_root = shard_folder(root)
    if shard_root.exists():
        raise FileExistsError(
            f"{shard_root} holds shards of an earlier recording that were not merged. Rerun with --resume, which "
            "repairs and merges them, or merge what you want to keep with `lerobot-edit-dataset --operation.type "
            "merge`, then remove the folder."
        )
    context = mp.get_context("spawn")
    queue, processes, stats = context.Queue(), [], RecordingStats()
    for w in range(workers):
        shard_kwargs = dict(
            kwargs,
            repo_id=f"{repo_id}_shard{w}",
            root=shard_root / f"shard-{w}",
            episode_ids=episode_ids[w::workers],
            frame_budget=None if frame_budget is None else -(-frame_budget // workers),
            resume=False,
        )
        process = context.Process(target=_record_worker, args=(shard_kwargs, queue, os.getpid()))
        process.start()
        processes.append(process)
    errors = collect_shard_results(processes, queue, stats)
    with stop_signals_as_flag():  # the merge replaces root: it must not stop halfway
        merge_shards(root, repo_id, [shard_root / f"shard-{w}" for w in range(workers)], errors)
    if errors:
        print("Some workers failed; the episodes they finished were kept:\n  " + "\n  ".join(errors))
    return stats


def forward_stop(processes, signum: int) -> None:
    """Pass a stop signal on to the workers still running (after a terminal's Ctrl-C, which
    signals the whole process group, most already have it; a second one changes nothing)."""
    time.sleep(1.0)
    for process in processes:
        if process.is_alive():
            os.kill(process.pid, signum)


def collect_shard_results(processes, queue, stats: RecordingStats) -> list[str]:
    """Wait for every worker (forwarding Ctrl-C / SIGTERM to them); add up their stats, return their errors."""
    errors, pending = [], len(processes)
    with (
        tqdm(total=pending, desc=f"recording in {pending} processes", unit="shard") as bar,
        stop_signals_as_flag() as stop_requested,
    ):
        while pending:
            if stop_requested() and stats.stop_signal is None:
                stats.stop_signal = stop_requested.signal
                forward_stop(processes, stop_requested.signal)
            try:
                status, shard, result = queue.get(timeout=1.0)
            except queue_lib.Empty:
                if not any(process.is_alive() for process in processes):
                    errors.append(f"{pending} worker(s) exited without reporting (killed?)")
                    break
                continue
            pending -= 1
            if status == "ok":
                stats.add(result)
            else:
                errors.append(f"{shard.name}: {result}")
            bar.update()
    for process in processes:
        process.join()
    return errors


def parquet_files_readable(root: Path) -> bool:
    """Whether every parquet file of a dataset has its footer (a killed worker leaves one without)."""
    import pyarrow.parquet as pq

    try:
        for path in [*(root / "data").rglob("*.parquet"), *(root / "meta" / "episodes").rglob("*.parquet")]:
            pq.read_metadata(path)
    except (OSError, ValueError):
        return False
    return True


def merge_shards(root: Path, repo_id: str, shards: list[Path], errors: list[str]) -> None:
    """Merge ``root`` (if it exists) and the shards into ``root`` with LeRobot's ``aggregate_datasets``.

    Merged and empty shards are removed; an unreadable one is left on disk and reported in ``errors``.
    """
    from lerobot.datasets.aggregate import aggregate_datasets

    recorded = [shard for shard in shards if recorded_episode_ids(shard)]
    readable = [shard for shard in recorded if parquet_files_readable(shard)]
    errors += [
        f"{shard} has no finalised data files (its process was killed); left on disk"
        for shard in recorded
        if shard not in readable
    ]
    if readable:
        sources = ([root] if (root / "meta" / "info.json").exists() else []) + readable
        merged = shards[0].parent / "merged"
        aggregate_datasets(repo_ids=[repo_id] * len(sources), aggr_repo_id=repo_id, roots=sources, aggr_root=merged)
        known = [episode_ids.recorded(source) for source in sources]
        seeds = set().union(*(k.seeds for k in known))
        write_episode_ids(merged, [i for k in known for i in k.ids], seeds.pop() if len(seeds) == 1 else None)
        if settings := next((found for source in sources if (found := read_settings(source))), None):
            write_settings(merged, settings)
        shutil.rmtree(root, ignore_errors=True)
        shutil.move(str(merged), str(root))
    for shard in shards:
        if shard in readable or shard not in recorded:
            shutil.rmtree(shard, ignore_errors=True)
    with contextlib.suppress(OSError):
        shards[0].parent.rmdir()  # stays only when an unreadable shard was kept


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
) -> str:
    """What was recorded and how to train on it; ``hub`` names repo ids only (no local folder)."""
    counts = primitive_counts(dataset)
    hours = dataset.meta.total_frames / F.FPS / 3600
    labels = f"; **action labels:** {action_labels}" if action_labels else ""
    labels += "".join(f"; **{key}:** {value}" for key, value in sorted((world_kwargs or {}).items()))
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


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="plato-record", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--world", required=True, choices=sorted(WORLDS))
    parser.add_argument(
        "--source",
        choices=["scripted", "keyboard", "goal-demos"],
        default="scripted",
        help="scripted play, keyboard play, or 'goal-demos': every task's evaluation goal demos in "
        "turn (oracle data, one primitive per episode, to tell a data problem from a model one)",
    )
    budget = parser.add_mutually_exclusive_group()
    budget.add_argument("--episodes", type=int, help="number of episodes (in total, when resuming)")
    budget.add_argument("--hours", type=float, help="hours of play at 10 Hz instead of a number of episodes")
    parser.add_argument("--root", type=Path, required=True, help="dataset folder")
    parser.add_argument(
        "--repo-id", required=True, type=hub_repo_id, help="e.g. local/block2d_play or user/block2d_play"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=1, help="parallel recording processes (scripted play)")
    parser.add_argument("--resume", action="store_true", help="append to the dataset at --root")
    parser.add_argument("--video", action="store_true", help="also store rendered RGB frames as video")
    parser.add_argument("--max-episode-steps", type=int, default=2000, help="safety cap on one episode's length")
    parser.add_argument(
        "--close-every",
        type=float,
        default=60.0,
        metavar="SECONDS",
        help="close the data files this often (after the episode that crosses it): a SIGKILL or a "
        "full disk loses at most the episodes since the last close; --resume repairs the rest",
    )
    parser.add_argument(
        "--action-labels",
        choices=["phase", "carrot"],
        help="Block2D scripted play: 'phase' (default) records each stage's held target, 'carrot' the "
        "one-step waypoints of the released velocity profiles (an ablation; see docs/notes.md)",
    )
    parser.add_argument(
        "--yaw-range",
        choices=["full", "subset"],
        default=None,
        help="mug3d_platforms: initial mug yaw in [-pi, pi) (full, default) or [-pi/4, pi/4] "
        "(subset: the paper's (S) training cut)",
    )
    parser.add_argument("--push-to-hub", action="store_true", help="upload with LeRobot's push_to_hub when done")
    parser.add_argument("--private", action="store_true", help="create the Hub repo as private")
    args = parser.parse_args(argv)
    if args.episodes is None and args.hours is None:
        args.episodes = 20
    if args.source == "keyboard" and args.workers != 1:
        parser.error("keyboard play has one player: use --workers 1")
    if args.yaw_range and args.world != "mug3d_platforms":
        parser.error(f"--yaw-range is a Mug3D-Platforms option; {args.world!r} has no mug")
    if args.action_labels and (args.world != "block2d" or args.source != "scripted"):
        parser.error(
            "--action-labels applies to scripted Block2D play only (the 3D primitives always record phase targets)"
        )
    if args.world == "block2d" and args.source == "scripted" and args.action_labels is None:
        args.action_labels = "phase"
    if args.workers < 1 or (args.episodes is not None and args.episodes < 1):
        parser.error("--workers and --episodes must be positive")
    if args.hours is not None and not args.hours * 3600 * F.FPS >= 1:  # `not >=` also catches nan
        parser.error(
            f"--hours must cover at least one frame at {F.FPS} Hz (>= {1 / (3600 * F.FPS):.1e}), got {args.hours}"
        )
    if args.hours is not None and not math.isfinite(args.hours):
        parser.error(f"--hours must be a finite number of hours, got {args.hours}")
    if args.workers > 1:
        args.workers = clamp_workers(args.workers, args.episodes)
    if not args.close_every > 0:
        parser.error(f"--close-every must be a positive number of seconds, got {args.close_every}")
    if args.max_episode_steps < 1:
        parser.error(f"--max-episode-steps must be at least 1 (frames per episode), got {args.max_episode_steps}")
    return args


DISK_FULL = (errno.ENOSPC, errno.EFBIG, errno.EDQUOT)  # no space, a file-size limit (ulimit -f), a quota
DISK_FULL_TEXT = ("No space left on device", "File too large", "Disk quota exceeded")  # pyarrow's IOError text


def disk_full_cause(error: BaseException | None) -> OSError | None:
    """The full-disk or file-size-limit error behind ``error``, if any: LeRobot, reopening the damaged file
    in a ``finally``, often raises ``DatasetGenerationError`` on top of it."""
    while error is not None:
        if isinstance(error, OSError) and (error.errno in DISK_FULL or any(t in str(error) for t in DISK_FULL_TEXT)):
            return error
        error = error.__cause__ or error.__context__
    return None


def clamp_workers(workers: int, episodes: int | None) -> int:
    """No more workers than episodes or cores: each extra one only costs a start-up (64 for 4 episodes
    were unfinished after 120 s)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    clamped = max(1, min(workers, cores, episodes or workers))
    if clamped < workers:
        print(
            f"note: --workers {workers} clamped to {clamped} ({cores} cores"
            + (f", {episodes} episodes" if episodes else "")
            + ")"
        )
    return clamped


def root_before(root: Path) -> str | None:
    """ "absent" or "empty" when everything at ``root`` after this run will be this run's; else None."""
    if not root.exists():
        return "absent"
    return "empty" if root.is_dir() and not any(root.iterdir()) else None


def nothing_recorded(root: Path, stats: RecordingStats, before: str | None) -> SystemExit:
    """The exit for a run that saved no episode, leaving ``root`` as it found it (``root_before``).

    A dataset without episodes cannot be loaded: LeRobot would take it for a Hub dataset and end
    in an offline / not-found error, and the next run would refuse the folder as taken.
    """
    if before and root.exists():
        shutil.rmtree(root)  # only what this run created
        if before == "empty":
            root.mkdir()
    why = (
        "interrupted before the first episode finished"
        if stats.interrupted
        else "no episode produced a frame (keyboard play quit at once, or every episode ended at its first step)"
    )
    print(f"Nothing was recorded: {why}; {root} is left as it was.")
    return SystemExit(exit_code(stats) if stats.interrupted else 1)


def exit_code(stats: RecordingStats) -> int:
    """128 + the stop signal, as a shell reports a process it stopped (130 Ctrl-C, 143 SIGTERM)."""
    return 128 + int(stats.stop_signal)


def shard_folder(root: Path) -> Path:
    return root.parent / f"{root.name}{SHARDS_DIR}"


def repair_for_resume(root: Path, repo_id: str) -> None:
    """Before resuming: merge the shards a dead parent left behind, and cut a killed run's unreadable tail.

    Both print what they did; what they drop was never readable (files a kill left unclosed).
    """
    from plato_lerobot.datasets.repair import repair_tail

    shard_root = shard_folder(root)
    shards = sorted(p for p in shard_root.glob("shard-*") if p.is_dir()) if shard_root.exists() else []
    for path in [*shards, root]:
        if (path / "meta" / "info.json").exists():
            # A worker of a parent that just died may still be closing its shard (main holds root's lock).
            with writer_lock(path, "rerun with --resume") if path != root else contextlib.nullcontext():
                repair = repair_tail(path)
            if repair.changed:
                truncate_episode_ids(path, repair.kept_episodes)
                print(repair.describe(path))
    if shards:
        errors: list[str] = []
        merge_shards(root, repo_id, shards, errors)
        print(f"Merged the finished episodes of {len(shards)} leftover shard(s) from {shard_root} into {root}.")
        if errors:
            raise RuntimeError("Could not merge every leftover shard:\n  " + "\n  ".join(errors))


def check_resumable(root: Path, seed: int) -> None:
    """Refuse a resume that would duplicate or mix play seeds (``EpisodeIdsError`` names the reason)."""
    known = episode_ids.recorded(root)  # raises when the ids are missing or do not match the episodes
    if known.seeds and known.seeds != {seed}:
        recorded_with = ", ".join(str(s) for s in sorted(known.seeds))
        raise episode_ids.EpisodeIdsError(
            f"{root} was recorded with --seed {recorded_with}; resuming with --seed {seed} would record other play "
            f"(episode i plays seed + i). Rerun with --seed {recorded_with}"
            + (
                ", or record into a new --root."
                if len(known.seeds) == 1
                else " is a merge of several recordings: record into a new --root instead."
            )
        )


def truncate_episode_ids(root: Path, kept: int) -> None:
    """Make the ids file match the repaired episodes: the id columns of ``meta/episodes`` were cut with
    their rows; without them, cut the file (written before each close, so it may list more)."""
    saved = episode_ids.read_ids_file(root)
    if saved is None:
        return
    ids, seed = saved
    columns = episode_ids.read_id_columns(root)
    if columns is not None:
        ids = columns[0]
    elif len(ids) < kept:
        raise episode_ids.EpisodeIdsError(
            f"{root / EPISODE_IDS_FILE} lists {len(ids)} episode ids but {kept} episodes are readable; "
            f"--resume cannot tell which seeds the dataset holds. {episode_ids.FIX}"
        )
    write_episode_ids(root, ids[:kept], seed)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    follow_parent_from_env()  # started by plato-benchmark: stop when it dies
    import datasets

    datasets.disable_progress_bars()  # one bar per saved episode would bury ours
    quiet_missing_ffmpeg()  # LeRobot's ~100-line torchcodec warning per dataset opened, when FFmpeg is missing
    if args.video:
        note_missing_ffmpeg("plato-record")  # one line instead
    try:
        record_checked(args)
    except USER_ERRORS as error:  # the cause and its fix, in one line: no traceback
        raise SystemExit(f"plato-record: error: {error}") from None


# What a user can cause and fix (their messages name the fix); anything else is a bug and keeps its traceback.
USER_ERRORS = (
    FileExistsError,
    episode_ids.EpisodeIdsError,
    RecordingSettingsError,
    DatasetLockedError,
    HubUnreachableError,
    NoDisplayError,
)


def record_checked(args: argparse.Namespace) -> None:
    """Check what can be checked before any work, then record holding the root's writer lock."""
    if args.push_to_hub:
        require_hub_token()  # before recording, not after an hour of it
    if args.source == "keyboard":
        require_display()  # before the dataset is created, not after 2,000 idle frames
    frame_budget = None if args.hours is None else int(args.hours * 3600 * F.FPS)
    with writer_lock(args.root, "rerun with --resume"):  # one writer per root: a second one refuses, naming the PID
        try:
            record_locked(args, frame_budget)
        except Exception as raised:
            if (error := disk_full_cause(raised)) is None:
                raise
            raise SystemExit(
                f"plato-record: {error.strerror or error} while writing {args.root} ({error.filename or 'a data file'}): the "
                f"episodes since the last close are lost (the files are closed every --close-every "
                f"{args.close_every:g} s), every earlier one is kept. Free space (or raise the file-size limit), then "
                "rerun the same command with --resume: it repairs the unreadable tail and records the rest."
            ) from None


def record_locked(args: argparse.Namespace, frame_budget: int | None) -> None:
    """plato-record's work while it holds the root's writer lock."""
    before = root_before(args.root)
    settings = recording_settings(args.world, args.source, args.action_labels, args.yaw_range, args.video, F.FPS)
    if (args.root / "meta" / "info.json").exists() and not args.resume:
        raise FileExistsError(
            f"{args.root} already holds a dataset. Pass --resume to append to it, or choose another --root."
        )
    if args.resume:
        repair_for_resume(args.root, args.repo_id)
        check_resumable(args.root, args.seed)
        if note := check_resume(args.root, settings):
            print(f"note: {note}")
    episode_ids = episodes_to_record(args.root, args.resume, args.episodes if frame_budget is None else None)
    world_kwargs = {"yaw_range": args.yaw_range} if args.yaw_range else None
    common = {
        "world": args.world,
        "source": args.source,
        "seed": args.seed,
        "video": args.video,
        "max_episode_steps": args.max_episode_steps,
        "action_labels": args.action_labels,
        "close_every": args.close_every,
        "world_kwargs": world_kwargs,
        "settings": settings,
    }
    start = time.perf_counter()
    if args.workers == 1:
        stats = record_shard(
            repo_id=args.repo_id,
            root=args.root,
            episode_ids=episode_ids,
            frame_budget=frame_budget,
            resume=args.resume,
            **common,
        )
    else:
        stats = record_parallel(args.workers, args.root, args.repo_id, episode_ids, frame_budget, **common)
    if not recorded_episode_ids(args.root):
        raise nothing_recorded(args.root, stats, before)

    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset(args.repo_id, root=args.root)
    write_card(
        dataset,
        args.world,
        card_body(args.world, args.source, args.seed, dataset, args.action_labels, world_kwargs=world_kwargs),
    )
    print_summary(stats, dataset, time.perf_counter() - start)
    if stats.interrupted:
        print(
            f"Interrupted by {signal.Signals(stats.stop_signal).name}: every finished episode is saved; "
            "rerun the same command with --resume to record the rest."
        )
        raise SystemExit(exit_code(stats))
    if args.push_to_hub:
        from plato_lerobot.datasets.hub import push_dataset

        card = (args.world, args.source, args.seed, dataset, args.action_labels)
        push_dataset(
            dataset,
            args.world,
            card_body(*card, hub=True, world_kwargs=world_kwargs),
            card_body(*card, world_kwargs=world_kwargs),
            private=args.private,
        )


if __name__ == "__main__":
    main()
