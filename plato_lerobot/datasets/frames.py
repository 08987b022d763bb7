"""The one reader of a dataset's low-dimensional columns and of its episode offsets.

Segmentation, the play samplers, the hindsight goals of the LeRobot baselines and plato-diagnose
all work on play as flat arrays in frame order plus ``offsets`` (shape ``(E + 1,)``: episode ``e``
owns frames ``[offsets[e], offsets[e + 1])``). They read them here, straight from the parquet
files (or from a loaded dataset's Arrow table), without LeRobot's per-item loader: its video and
delta-timestamp machinery costs tens of ms per item, and these columns are a few MB.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from plato_lerobot.datasets.integrity import require_readable


def episode_offsets(episode_index: np.ndarray) -> np.ndarray:
    """Offsets of a frame-ordered ``episode_index`` column; a ValueError if an episode's frames are not contiguous."""
    episode_index = np.asarray(episode_index).reshape(-1)
    if len(episode_index) == 0:
        return np.zeros(1, dtype=np.int64)
    change = np.flatnonzero(np.diff(episode_index)) + 1
    offsets = np.concatenate([[0], change, [len(episode_index)]]).astype(np.int64)
    if len(np.unique(episode_index[offsets[:-1]])) != len(offsets) - 1:
        raise ValueError("the frames of an episode are not contiguous")
    return offsets


def column_array(column: pa.Array | pa.ChunkedArray) -> np.ndarray:
    """An Arrow column as numpy: a vector feature (fixed-size list) as ``(N, d)``, a scalar one as ``(N,)``.

    LeRobot stores shape-(1,) features as scalars and vectors as fixed-size lists (plain lists after
    its merge and delete tools); flattening the Arrow list avoids materialising one Python object per frame.
    """
    if isinstance(column, pa.ChunkedArray):
        column = column.combine_chunks()
    if pa.types.is_fixed_size_list(column.type) or pa.types.is_list(column.type) or pa.types.is_large_list(column.type):
        return column.flatten().to_numpy(zero_copy_only=False).reshape(len(column), -1)
    return column.to_numpy(zero_copy_only=False)


def read_frame_table(root: Path | str, columns: list[str], repo_id: str | None = None) -> pa.Table:
    """``columns`` of every frame of the dataset on disk, in ``index`` order (checked to be 0..N-1)."""
    files = sorted(Path(root).glob("data/*/*.parquet"))
    if not files:
        raise FileNotFoundError(f"no data/*/*.parquet under {root}: is the dataset downloaded?")
    require_readable(root)  # names a truncated file and the fix, where pyarrow names none
    table = pa.concat_tables(pq.read_table(f, columns=columns) for f in files).sort_by("index")
    index = table.column("index").to_numpy()
    if not np.array_equal(index, np.arange(len(index))):
        raise ValueError(f"dataset {repo_id or root}: frame 'index' is not 0..N-1 in the parquet files.")
    return table


def read_columns(
    root: Path | str, columns: list[str], repo_id: str | None = None
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """``columns`` of every frame (``index`` order) as numpy arrays (:func:`column_array`), and the episode offsets."""
    wanted = list(dict.fromkeys(["index", "episode_index", *columns]))
    table = read_frame_table(root, wanted, repo_id)
    arrays = {key: column_array(table.column(key)) for key in columns}
    return arrays, episode_offsets(table.column("episode_index").to_numpy())
