"""``episodes``: each ``meta/episodes`` row (``length``, ``dataset_from_index``/``to_index``, its data
file) matches the data rows; ``frame_index`` counts 0..length-1; ``timestamp`` is ``frame_index / fps``.
"""

from __future__ import annotations

import numpy as np

from lerobot_lang.check.data import Dataset
from lerobot_lang.check.report import ERROR, Collector

TIMESTAMP_ATOL = 1e-4


def check(ds: Dataset, out: Collector) -> None:
    """Each meta/episodes row against the data rows it points to."""
    meta, fps = ds.meta, ds.info.fps
    by_file = {data.chunk_file: data for data in ds.files}
    for i, episode in enumerate(meta["episode_index"]):
        where = meta["_file"][i]
        data = by_file.get((meta["data/chunk_index"][i], meta["data/file_index"][i]))
        if data is None:
            out.add("episodes", ERROR, where, "data/chunk_index, data/file_index",
                    f"points to chunk {meta['data/chunk_index'][i]} file {meta['data/file_index'][i]}, "
                    "which is not a readable data file", episode=episode)
            continue
        rows = np.flatnonzero(data.episode_index == episode)
        length = meta["length"][i]
        if len(rows) != length:
            out.add("episodes", ERROR, where, "length", f"says {length} frames, {data.relpath} has {len(rows)} rows "
                    "of this episode", episode=episode)
            continue
        if data.index is not None:
            index = data.index[rows]
            start, stop = meta["dataset_from_index"][i], meta["dataset_to_index"][i]
            if not np.array_equal(index, np.arange(start, stop)):
                out.add("episodes", ERROR, where, "dataset_from_index, dataset_to_index",
                        f"say rows {start}..{stop}, the index column of {data.relpath} has "
                        f"{index.min()}..{index.max() + 1}", episode=episode)
        frame_index = data.frame_index[rows]
        if not np.array_equal(frame_index, np.arange(length)):
            out.add("episodes", ERROR, data.relpath, "frame_index", f"is not 0..{length - 1} in order", episode=episode)
            continue
        timestamp = data.timestamp[rows].astype(np.float64)
        late = np.abs(timestamp - frame_index / fps) > TIMESTAMP_ATOL
        if late.any():
            frame = int(np.flatnonzero(late)[0])
            out.add("episodes", ERROR, data.relpath, "timestamp", f"frame {frame} is at {timestamp[frame]:.6f}s, "
                    f"expected frame_index / fps = {frame / fps:.6f}s", episode=episode)
