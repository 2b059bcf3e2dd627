"""One table read per training sample for lerobot's delta-indexed keys, with ``--dataset.video_backend=frame_cache``.

lerobot 0.6.1's dataset reader fetches a sample's delta window (``delta_timestamps``: the frame pair
FCVN asks for, the action chunk ACT asks for) with one ``hf_dataset[key][indices]`` per key, and then
one more ``hf_dataset[indices]["timestamp"]`` per video key. Each of those reads makes ``datasets``
deep-copy the dataset's ``Features`` and format a whole column view; on a 64² PNG pick build a
frame-pair sample costs 35 ms that way against 2.6 ms for a single frame, and 61 % of it is
``datasets.Features.copy`` (issue 15, ``benchmarks/profile_sample_loading.py``).

With the ``frame_cache`` backend selected (the same opt-in as :mod:`lerobot_lang.frame_cache`, whose
``install`` calls :func:`install` with its name), it makes the reader take the keys that share a window
from **one** row read (``hf_dataset.select_columns(keys)[rows]``, through lerobot's own torch
transform: one read for FCVN's frame pair, one for an action chunk) and the video
keys' timestamps from the ``timestamp`` column of the row table. The values are the ones lerobot's
reads return (``tests/test_delta_rows.py``); every other backend keeps lerobot's reads unchanged.

Both reads, the sample's own row (lerobot's ``get_item`` reads ``hf_dataset[idx]``) and its windows,
come from the reader's :class:`lerobot_lang.row_table.RowTable` (the dataset read once), so that no
sample goes through ``datasets``' row formatting; a key the table holds only as per-row values falls
back to the one-read window above.
"""

from __future__ import annotations

import torch

from lerobot_lang.row_table import (
    TableRows,
    episodes_of,
    source_dataset,
    table_of,
    tasks_of,
)


def _relative(reader, absolute: list[int]) -> list[int]:
    mapping = reader._absolute_to_relative_idx
    return absolute if mapping is None else [mapping[i] for i in absolute]


def query_rows_once(reader, query_indices: dict[str, list[int]]) -> dict[str, torch.Tensor]:
    """Each non-video key's window, stacked as lerobot stacks it: one read per distinct window (FCVN's
    frame pair on the observations, its action chunk on the action), of those keys' columns only."""
    windows: dict[tuple[int, ...], list[str]] = {}
    for key, rows in query_indices.items():
        if key not in reader._meta.video_keys:
            windows.setdefault(tuple(rows), []).append(key)
    table, result = table_of(reader), {}
    for rows, keys in windows.items():
        relative = _relative(reader, list(rows))
        from_table = {k: table.rows(k, relative) for k in keys}
        result.update({k: v for k, v in from_table.items() if v is not None})
        rest = [k for k, v in from_table.items() if v is None]
        if rest:
            batch = _columns(reader, rest)[relative]
            result.update({k: torch.stack(batch[k]) for k in rest})
    return result


def _columns(reader, keys: list[str]):
    """``hf_dataset`` restricted to ``keys`` (a row read then decodes no other image column), kept per reader."""
    dataset = source_dataset(reader)
    views = getattr(reader, "_lerobot_lang_views", None)
    if views is None or views[0] is not dataset:
        views = reader._lerobot_lang_views = (dataset, {})
    if tuple(keys) not in views[1]:
        views[1][tuple(keys)] = dataset.select_columns(keys)
    return views[1][tuple(keys)]


def timestamps_of(reader, absolute: list[int]) -> list[float]:
    """The ``timestamp`` values of ``absolute`` rows, from the reader's row table."""
    return table_of(reader).rows("timestamp", _relative(reader, absolute)).tolist()


def install(backend: str) -> None:
    """Put the one-read paths in front of lerobot's ``DatasetReader`` methods, for readers of ``backend``."""
    from lerobot.datasets.dataset_reader import DatasetReader

    lerobot_query = DatasetReader._query_hf_dataset
    if getattr(lerobot_query, "delta_rows", False):
        return
    lerobot_timestamps = DatasetReader._get_query_timestamps
    lerobot_get_item = DatasetReader.get_item

    def get_item(self, idx):
        if self._video_backend != backend:
            return lerobot_get_item(self, idx)
        dataset, episodes, tasks = self.hf_dataset, self._meta.episodes, self._meta.tasks
        self.hf_dataset = TableRows(table_of(self))  # lerobot's get_item reads its row from the table,
        self._meta.episodes = episodes_of(self) or episodes  # its episode's from the episodes read once
        self._meta.tasks = tasks_of(self) or tasks  # and its sentence from the task names read once
        try:
            return lerobot_get_item(self, idx)
        finally:
            self.hf_dataset, self._meta.episodes, self._meta.tasks = dataset, episodes, tasks

    def _query_hf_dataset(self, query_indices):
        if self._video_backend != backend:
            return lerobot_query(self, query_indices)
        return query_rows_once(self, query_indices)

    def _get_query_timestamps(self, current_ts, query_indices=None):
        if self._video_backend != backend or query_indices is None:
            return lerobot_timestamps(self, current_ts, query_indices)
        return {key: timestamps_of(self, query_indices[key]) if key in query_indices else [current_ts]
                for key in self._meta.video_keys}

    _query_hf_dataset.delta_rows = True
    _query_hf_dataset.__doc__ = "lerobot's _query_hf_dataset; one row read with frame_cache (lerobot_lang.delta_rows)"
    _get_query_timestamps.__doc__ = "lerobot's _get_query_timestamps; a cached column with frame_cache"
    get_item.__doc__ = "lerobot's get_item; the row from lerobot_lang.row_table with frame_cache"
    DatasetReader.get_item = get_item
    DatasetReader._query_hf_dataset = _query_hf_dataset
    DatasetReader._get_query_timestamps = _get_query_timestamps
