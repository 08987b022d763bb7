"""The recording loop and its dataset I/O behind ``plato-record``: episodes played and saved one by one.

Episode ``i`` is always played with seed ``seed + i`` and ``meta/plato_episode_ids.json`` lists the
ids a dataset holds, so a resumed or parallel recording holds the same episodes as an uninterrupted
one. The files are closed every ``close_every`` seconds (:class:`EpisodeSink`), so a SIGKILL or a
full disk loses at most the episodes since the last close; :func:`repair_for_resume` repairs such a
tail first (``repair.py``) and merges the shards a dead parallel run left. What plays is
``record_sources.py``, the stop flag ``record_signals.py``, the workers ``record_parallel.py``,
the card and summary ``record_report.py``, the command ``scripts/plato_record.py``."""

from __future__ import annotations

import contextlib
import shutil
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from plato_lerobot import features as F
from plato_lerobot.datasets import episode_ids
from plato_lerobot.datasets.lock import writer_lock
from plato_lerobot.datasets.record_signals import stop_signals_as_flag
from plato_lerobot.datasets.record_sources import VIDEO_KEY, GoalDemoWorlds, dataset_features, make_player, make_world
from plato_lerobot.datasets.recording_settings import (
    RecordingSettingsError,
    read_settings,
    write_settings,
)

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
    kind_weights: dict[str, float] | None = None,
    progress: bool = True,
    close_every: float = 60.0,
    world_kwargs: dict | None = None,
    settings: dict | None = None,
    on_episode: Callable[[RecordingStats], None] | None = None,
) -> RecordingStats:
    """Record ``episode_ids`` (episode i plays with seed ``seed + i``) into the dataset at ``root``.

    ``on_episode`` gets each saved episode's stats (a parallel worker reports them to the parent's
    progress bar, since its own is off).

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
                rng = np.random.default_rng([seed, episode])
                player = make_player(source, world, episode_env, rng, action_labels, kind_weights)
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
                saved = RecordingStats(1, frames, runs, primitives)
                stats.add(saved)
                if on_episode is not None:
                    on_episode(saved)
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
