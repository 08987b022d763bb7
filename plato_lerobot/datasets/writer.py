"""Saving image-less episodes at simulation speed, in LeRobot's own format.

LeRobot 0.6.1's ``DatasetWriter.save_episode`` passes every episode through ``embed_images``: a
row-by-row ``datasets.map(embed_table_storage)`` that re-parses the table's features for every
frame, ~1 ms per frame for our nine columns even when the dataset has no image at all (83-86 % of
``save_episode``; ``benchmarks/bench_record.py``). No argument of ``save_episode`` or
``LeRobotDataset.create`` skips it. LeRobot's own dataset tools (``dataset_tools``,
``aggregate``) do skip it when a dataset has no image keys, but only when they copy datasets.

``ImagelessEpisodeWriter`` applies that same rule while recording. Frames still go through
LeRobot's ``add_frame`` (its validation, timestamps, frame indices); saving then writes the
episode's parquet rows with pyarrow in LeRobot's schema and file layout (chunk/file indices,
size-capped data files, a fresh file when a recording resumes) and hands the episode's metadata and
statistics to LeRobot's own ``compute_episode_stats`` and ``LeRobotDatasetMetadata.save_episode``.
What lands on disk is what ``save_episode`` writes (tests/datasets/test_record.py compares both).
Datasets with cameras keep LeRobot's ``save_episode``, which encodes their videos.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from lerobot.datasets.compute_stats import compute_episode_stats
from lerobot.datasets.feature_utils import get_hf_features_from_features, validate_episode_buffer
from lerobot.datasets.io_utils import get_file_size_in_mb
from lerobot.datasets.utils import update_chunk_file_indices


def episode_writer(dataset):
    """What saves ``dataset``'s episodes: this fast writer, or LeRobot's own when there are cameras.

    Both offer ``save_episode()`` and ``finalize()``.
    """
    if dataset.meta.image_keys or dataset.meta.video_keys:
        return dataset
    return ImagelessEpisodeWriter(dataset)


class ImagelessEpisodeWriter:
    """``save_episode``/``finalize`` for a LeRobotDataset without image or video features."""

    def __init__(self, dataset) -> None:
        meta = dataset.meta
        if meta.image_keys or meta.video_keys:
            raise ValueError(
                f"{meta.root} has camera features {meta.image_keys + meta.video_keys}; "
                "save its episodes with LeRobot's dataset.save_episode(), which encodes them."
            )
        unsupported = [k for k, ft in meta.features.items() if len(ft["shape"]) > 1 or ft["dtype"] == "string"]
        if unsupported:
            raise ValueError(f"ImagelessEpisodeWriter writes scalar and vector features only, not {unsupported}.")
        self.dataset, self.meta = dataset, meta
        self.schema = get_hf_features_from_features(meta.features).arrow_schema  # with LeRobot's HF metadata
        self.parquet: pq.ParquetWriter | None = None
        self.chunk_file = self._first_data_file()
        self.file_start_frame = meta.total_frames

    def _first_data_file(self) -> tuple[int, int]:
        """(chunk, file) of the next data file: (0, 0), or the one after the last episode's (resume)."""
        if self.meta.total_episodes == 0:
            return 0, 0
        last = self.meta.episodes[-1]
        return update_chunk_file_indices(last["data/chunk_index"], last["data/file_index"], self.meta.chunks_size)

    def _episode_columns(self, buffer: dict, task_indices: dict[str, int]) -> dict[str, np.ndarray]:
        """Every column of the episode as one array, in feature order, as LeRobot computes its stats."""
        length, first_frame = buffer["size"], self.meta.total_frames
        derived = {
            "index": np.arange(first_frame, first_frame + length),
            "episode_index": np.full(length, buffer["episode_index"]),
            "task_index": np.array([task_indices[task] for task in buffer["task"]]),
        }
        columns = {}
        for key, ft in self.meta.features.items():
            values = derived[key] if key in derived else np.stack(buffer[key])
            columns[key] = values.reshape(length) if tuple(ft["shape"]) == (1,) else values
        return columns

    def _table(self, columns: dict[str, np.ndarray]) -> pa.Table:
        """The episode's rows in the dataset's schema (values cast to the stored dtypes, as datasets does)."""
        arrays = []
        for field in self.schema:
            values = columns[field.name]
            if pa.types.is_fixed_size_list(field.type):
                item = field.type.value_type
                flat = pa.array(values.reshape(-1).astype(item.to_pandas_dtype()), type=item)
                arrays.append(pa.FixedSizeListArray.from_arrays(flat, values.shape[1]))
            else:
                arrays.append(pa.array(values.astype(field.type.to_pandas_dtype()), type=field.type))
        return pa.Table.from_arrays(arrays, schema=self.schema)

    def _data_file_for(self, num_frames: int) -> tuple[int, int]:
        """LeRobot's rule: start a new data file when this episode would push it past the size cap."""
        if self.parquet is not None:
            size_mb = get_file_size_in_mb(self._path(*self.chunk_file))
            frames_in_file = self.meta.total_frames - self.file_start_frame
            per_frame = size_mb / frames_in_file if frames_in_file else 0.0
            if size_mb + per_frame * num_frames >= self.meta.data_files_size_in_mb:
                self.parquet.close()
                self.parquet = None
                self.chunk_file = update_chunk_file_indices(*self.chunk_file, self.meta.chunks_size)
                self.file_start_frame = self.meta.total_frames
        return self.chunk_file

    def _path(self, chunk: int, file: int):
        return self.meta.root / self.meta.data_path.format(chunk_index=chunk, file_index=file)

    def save_episode(self, episode_metadata: dict | None = None) -> None:
        """Write the episode buffered by ``dataset.add_frame`` and start a new one.

        ``episode_metadata`` adds columns to the episode's row in ``meta/episodes`` (LeRobot's
        ``save_episode`` stores whatever it is given there; its merge copies them).
        """
        buffer = self.dataset.writer.episode_buffer
        validate_episode_buffer(buffer, self.meta.total_episodes, self.meta.features)
        tasks = list(dict.fromkeys(buffer["task"]))
        self.meta.save_episode_tasks(tasks)
        columns = self._episode_columns(buffer, {task: self.meta.get_task_index(task) for task in tasks})
        stats = compute_episode_stats(columns, self.meta.features)

        length, first_frame = buffer["size"], self.meta.total_frames
        chunk, file = self._data_file_for(length)
        if self.parquet is None:
            path = self._path(chunk, file)
            path.parent.mkdir(parents=True, exist_ok=True)
            self.parquet = pq.ParquetWriter(path, schema=self.schema, compression="snappy", use_dictionary=True)
        self.parquet.write_table(self._table(columns))
        location = {
            "data/chunk_index": chunk,
            "data/file_index": file,
            "dataset_from_index": first_frame,
            "dataset_to_index": first_frame + length,
            **(episode_metadata or {}),
        }
        self.meta.save_episode(int(buffer["episode_index"]), length, tasks, stats, location)
        self.dataset.clear_episode_buffer()

    def finalize(self) -> None:
        """Close the data file (its parquet footer), then let LeRobot finalise the metadata."""
        if self.parquet is not None:
            self.parquet.close()
            self.parquet = None
        self.dataset.finalize()
