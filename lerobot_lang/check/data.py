"""The dataset as the check families see it: its metadata and its data parquet files, read once."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_lang.check.report import ERROR, Collector


@dataclass
class DataFile:
    """One data parquet file, with the per-row arrays every check needs."""

    relpath: str
    table: object  # pyarrow.Table
    episode_index: np.ndarray
    frame_index: np.ndarray
    timestamp: np.ndarray
    chunk_file: tuple[int, int]
    index: np.ndarray | None = None  # the global frame index column, when present


@dataclass
class Dataset:
    """What the ``metadata`` check read, handed to every other family."""

    root: Path
    info: object  # lerobot's DatasetInfo
    meta: dict  # the meta/episodes columns (without stats/*), plus "_file": each row's parquet
    stats: dict  # meta/stats.json ({} when unreadable)
    files: list[DataFile]
    progress: bool = False  # show progress bars (the video decoding)


def load_data_files(root: Path, out: Collector) -> list[DataFile]:
    """Every readable ``data/*/*.parquet`` with its locating columns (problems are ``schema`` findings)."""
    import pyarrow.parquet as pq

    files = []
    for path in sorted((root / "data").glob("*/*.parquet")):
        relpath = rel(root, path)
        try:
            table = pq.read_table(path)
        except (OSError, ValueError) as error:
            out.add("schema", ERROR, relpath, "", f"unreadable parquet: {error}")
            continue
        columns = {}
        for name in ("episode_index", "frame_index", "timestamp"):
            if name not in table.column_names:
                out.add("schema", ERROR, relpath, name, "missing column (needed to locate episodes)")
                break
            columns[name] = table.column(name).to_numpy()
        else:
            index = table.column("index").to_numpy() if "index" in table.column_names else None
            files.append(DataFile(relpath, table, chunk_file=chunk_file(path), index=index, **columns))
    if not files:
        out.add("schema", ERROR, "data", "", "no readable data parquet files")
    return files


def chunk_file(path: Path) -> tuple[int, int]:
    """(chunk index, file index) from ``data/chunk-XXX/file-YYY.parquet``."""
    try:
        return int(path.parent.name.split("-")[-1]), int(path.stem.split("-")[-1])
    except ValueError:
        return (-1, -1)


def rel(root: Path, path: Path) -> str:
    return path.relative_to(root).as_posix()


def episode_slices(data: DataFile) -> Iterator[tuple[int, int, int]]:
    """(episode, first row, end row) of each run of equal episode_index in the file."""
    starts = np.flatnonzero(np.diff(data.episode_index, prepend=data.episode_index[:1] - 1))
    ends = np.append(starts[1:], len(data.episode_index))
    for start, end in zip(starts, ends, strict=True):
        yield int(data.episode_index[start]), int(start), int(end)


def storage(array):
    """The storage array of an arrow extension array, else the array."""
    import pyarrow as pa

    return array.storage if isinstance(array.type, pa.ExtensionType) else array


def is_list(type_) -> bool:
    import pyarrow as pa

    return pa.types.is_list(type_) or pa.types.is_fixed_size_list(type_) or pa.types.is_large_list(type_)
