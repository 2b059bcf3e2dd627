"""Every row of a dataset read once, with ``--dataset.video_backend=frame_cache``: no ``datasets`` formatting per sample.

lerobot 0.6.1's reader answers each sample with ``hf_dataset[idx]`` (``datasets`` formats the whole
row through lerobot's ``hf_transform_to_torch``: about 1 ms on a 64² PNG pick build, a PNG decode
included) and one more row read per delta window (:mod:`lerobot_lang.delta_rows`). After the frame
cache and the one-read windows, those formatted row reads were what kept sample loading at 2.3 × the
fastest image policy's training samples/s (issue 15 asks for 5 ×; RESULTS.md).

:class:`RowTable` reads the reader's ``hf_dataset`` once, column by column, into what
``hf_transform_to_torch`` makes of a row: float columns (and fixed-length lists of them) become one
float32 tensor, integer ones int64, booleans bool; RGB image columns (PNG storage) are decoded once
into a uint8 ``(rows, 3, H, W)`` array and turned into float32 ``(3, H, W)`` in [0, 1] per sample, as
``ToTensor`` does; every other column (the language columns, strings, other image modes) is read
once through lerobot's transform and each sample gets a copy of its row's value. A sample is then a
few tensor indexings; the values, dtypes and shapes equal lerobot's (``tests/test_row_table.py``).

Memory: the table holds the dataset's non-video columns in RAM, decoded (a 64² PNG camera is 12 KB
a frame; 17,500 frames are 215 MB), once per process that reads it (lerobot-train's loader workers
each build their own). The table is built on a reader's first sample and rebuilt when its
``hf_dataset`` is replaced (lerobot reloads it after a dataset grows). The episodes table lerobot
reads two or three times a sample is read once too (:class:`EpisodeRows`), and so is the task table's
sentence lookup (:class:`TaskNames`). Selected with the frame cache
(:mod:`lerobot_lang.frame_cache`); every other backend keeps lerobot's reads.
"""

from __future__ import annotations

import io

import numpy as np
import pyarrow as pa
import torch


class RowTable:
    """The rows of one ``hf_dataset``, as lerobot's torch transform returns them (module doc)."""

    def __init__(self, hf_dataset):
        self.source = hf_dataset
        self.length = len(hf_dataset)
        table = hf_dataset.with_format("arrow")[:]  # the rows in the dataset's order (any index mapping applied)
        self.tensors: dict[str, torch.Tensor] = {}
        self.frames: dict[str, np.ndarray] = {}
        self.values: dict[str, list] = {}
        rest = []
        for key, feature in hf_dataset.features.items():
            column = table.column(key)
            tensor = _numeric_column(column, self.length)
            if tensor is not None:
                self.tensors[key] = tensor
                continue
            frames = _rgb_frames(column, feature) if _is_image(feature) else None
            if frames is not None:
                self.frames[key] = frames
                continue
            rest.append(key)
        if rest:  # one formatted read of what the table cannot hold as arrays
            read = hf_dataset.select_columns(rest)[:]
            self.values = {key: list(read[key]) for key in rest}
        self.keys = list(hf_dataset.features)
        self.arrays = {key: tensor.numpy() for key, tensor in self.tensors.items()}  # views: a row copy in 3 us, not 8

    def row(self, idx: int) -> dict:
        """Row ``idx`` (an index into ``hf_dataset``) as ``hf_dataset[idx]`` returns it."""
        item = {}
        for key in self.keys:
            if key in self.arrays:
                item[key] = _row_tensor(self.arrays[key], idx)
            elif key in self.frames:
                item[key] = _chw_float(self.frames[key][idx])
            else:
                item[key] = _plain_copy(self.values[key][idx])
        return item

    def rows(self, key: str, indices: list[int]) -> torch.Tensor | None:
        """``key``'s values at ``indices`` stacked as lerobot stacks a delta window, or None when the
        table holds ``key`` only as per-row values."""
        if key in self.tensors:
            return self.tensors[key][indices]
        if key in self.frames:  # one gather and one conversion: the values of stacking each row's _chw_float
            return _chw_float(self.frames[key][indices])
        return None


def source_dataset(reader):
    """The reader's ``datasets.Dataset``, also while :class:`TableRows` stands in for it."""
    dataset = reader.hf_dataset
    return dataset.table.source if isinstance(dataset, TableRows) else dataset


def table_of(reader) -> RowTable:
    """The reader's :class:`RowTable`, built on first use and again after ``hf_dataset`` changes."""
    dataset = source_dataset(reader)
    table = getattr(reader, "_lerobot_lang_rows", None)
    if table is None or table.source is not dataset or table.length != len(dataset):
        table = reader._lerobot_lang_rows = RowTable(dataset)
    return table


class TableRows:
    """Stands in for ``reader.hf_dataset`` inside lerobot's ``get_item``: ``[idx]`` is a table row."""

    def __init__(self, table: RowTable):
        self.table = table

    def __getitem__(self, idx):
        return self.table.row(int(idx))

    def __len__(self) -> int:
        return self.table.length


class EpisodeRows:
    """Stands in for ``meta.episodes`` inside lerobot's ``get_item``: ``[ep]`` is the episode's row,
    read from one column read of the episodes table (lerobot reads the row two or three times a
    sample, 0.3 ms each on a video build's table with its per-feature stats)."""

    def __init__(self, episodes):
        self.source = episodes
        self.columns = episodes[:]
        self.length = len(episodes)
        self.cached: dict[int, dict] = {}

    def __getitem__(self, index):
        index = int(index)
        if index not in self.cached:
            if not -self.length <= index < self.length:
                raise IndexError(f"episode {index} of {self.length}")
            self.cached[index] = {key: values[index] for key, values in self.columns.items()}
        return _plain_copy(self.cached[index])

    def __len__(self) -> int:
        return self.length


def episodes_of(reader) -> EpisodeRows | None:
    """The reader's :class:`EpisodeRows` (None while the metadata has no episodes table)."""
    episodes = reader._meta.episodes
    if isinstance(episodes, EpisodeRows):
        return episodes
    if episodes is None:
        return None
    rows = getattr(reader, "_lerobot_lang_episodes", None)
    if rows is None or rows.source is not episodes:
        rows = reader._lerobot_lang_episodes = EpisodeRows(episodes)
    return rows


class TaskNames:
    """Stands in for ``meta.tasks`` inside lerobot's ``get_item``, which reads a sample's sentence as
    ``meta.tasks.iloc[task_index].name`` (a pandas row lookup, 0.15 ms a sample): the same positional
    lookup over the task table's index, read once."""

    def __init__(self, tasks):
        self.source = tasks
        self.names = list(tasks.index)
        self.iloc = self

    def __getitem__(self, position):
        return _Named(self.names[int(position)])


class _Named:
    __slots__ = ("name",)

    def __init__(self, name):
        self.name = name


def tasks_of(reader) -> TaskNames | None:
    """The reader's :class:`TaskNames` (None while the metadata has no task table)."""
    tasks = reader._meta.tasks
    if isinstance(tasks, TaskNames) or tasks is None:
        return tasks
    names = getattr(reader, "_lerobot_lang_tasks", None)
    if names is None or names.source is not tasks:
        names = reader._lerobot_lang_tasks = TaskNames(tasks)
    return names


def _plain_copy(value):
    """A deep copy of lists and dicts of immutable values (what a formatted row holds), without
    ``copy.deepcopy``'s memo bookkeeping (7 x faster on a language row)."""
    if isinstance(value, list):
        return [_plain_copy(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain_copy(v) for k, v in value.items()}
    return value


def _numeric_column(column: pa.ChunkedArray, length: int) -> torch.Tensor | None:
    """A numeric column or a fixed-length list of numbers as one tensor (dtype as ``torch.tensor`` of
    the row's Python values gives it), else None."""
    array = column.combine_chunks() if column.num_chunks != 1 else column.chunk(0)
    if array.null_count:
        return None
    kind = array.type
    shape = [length]
    while pa.types.is_fixed_size_list(kind) or pa.types.is_list(kind) or pa.types.is_large_list(kind):
        if not pa.types.is_fixed_size_list(kind):
            sizes = array.value_lengths().to_numpy(zero_copy_only=False) if len(array) else np.array([0])
            if len(set(sizes.tolist())) != 1:
                return None  # ragged lists: not one tensor
            size = int(sizes[0])
        else:
            size = kind.list_size
        if array.null_count:
            return None
        shape.append(size)
        array = array.flatten()
        kind = array.type
    if array.null_count:
        return None
    if pa.types.is_floating(kind):
        dtype = torch.float32
    elif pa.types.is_integer(kind):
        dtype = torch.int64
    elif pa.types.is_boolean(kind):
        dtype = torch.bool
    else:
        return None
    values = np.asarray(array.to_numpy(zero_copy_only=False)).reshape(shape)
    return torch.from_numpy(values.copy()).to(dtype)


def _is_image(feature) -> bool:
    import datasets

    return isinstance(feature, datasets.Image)


def _rgb_frames(column: pa.ChunkedArray, feature) -> np.ndarray | None:
    """Every image of an RGB image column decoded once, (rows, 3, H, W) uint8; None for any other mode."""
    from PIL import Image

    frames = []
    for value in column.to_pylist():
        if value is None or value.get("bytes") is None:
            return None  # images stored by path: leave them to lerobot's reads
        with Image.open(io.BytesIO(value["bytes"])) as image:
            if image.mode != "RGB":
                return None
            frames.append(np.asarray(image).transpose(2, 0, 1))
    if not frames or len({f.shape for f in frames}) != 1:
        return None
    return np.ascontiguousarray(np.stack(frames))


def _chw_float(frames: np.ndarray) -> torch.Tensor:
    """(..., 3, H, W) uint8 -> float32 in [0, 1], as torchvision's ``ToTensor`` makes of each (H, W, 3) image."""
    return torch.from_numpy(frames).float().div_(255)


def _row_tensor(array: np.ndarray, idx: int) -> torch.Tensor:
    """Row ``idx`` of a column array as a tensor of its own (0-d for a scalar column)."""
    value = array[idx]
    return torch.from_numpy(value.copy()) if array.ndim > 1 else torch.as_tensor(value)
