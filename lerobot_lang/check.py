"""``lerobot-lang check``: is a LeRobot v3.0 dataset on disk complete and consistent?

:func:`check_dataset` runs every check and returns a :class:`CheckReport` (``.ok`` is False as
soon as one finding is an error). The checks, each named in its findings:

* ``metadata``: ``meta/info.json`` loads as lerobot's ``DatasetInfo``; ``meta/stats.json``,
  ``meta/tasks.parquet`` and ``meta/episodes/`` are there; the info totals match.
* ``schema``: each data parquet has exactly the non-video features of ``info.json``, with the
  declared dtype and shape (shapes are read from the list lengths, so a (6, 5) feature stored
  with 4 rows is caught); the language columns cast to lerobot's language row types.
* ``episodes``: each ``meta/episodes`` row (``length``, ``dataset_from_index``/``to_index``, its
  data file) matches the data rows; ``frame_index`` counts 0..length-1; ``timestamp`` is
  ``frame_index / fps``.
* ``values``: no NaN/inf in any float feature; every value of the data features (not lerobot's
  index columns) within the ``min``/``max`` of ``meta/stats.json`` (out-of-range values mean stale
  or wrong statistics).
* ``language``: lerobot's own validators, the ones ``lerobot-annotate`` runs before writing:
  each row through the annotation writer's row checks, each episode through ``StagingValidator``
  (style routing, camera field, interjection/speech pairs, plan refreshes), plus the writer's
  invariant that the persistent rows are identical on every frame of an episode.
* ``videos``: each camera of each episode decodes (lerobot's ``decode_video_frames``, backend
  pyav) at its first, middle and last frame, within lerobot's default timestamp tolerance, and
  with the shape of ``info.json``.
* ``task_spec``: for our builders' datasets (``meta/lerobot_lang/episodes.jsonl``), the sentence,
  its paraphrases (the ``task_aug`` rows) and the interjections parse
  (``lerobot_lang.language.parser.parse_command``) to the recorded task spec; skipped with a note
  for other datasets. A recorded human sentence that its builder already flagged (the entry's
  ``info["warnings"]``, e.g. an LP ``voice`` our parser reads differently) is a warning, not an error.

Every builder (``dataset_builders.writer``'s last step, and ``augment``) runs this check on the
staged dataset and publishes nothing if it fails (:func:`check_before_publish`, exit code 1).

Fast on big datasets: everything but the video decoding is vectorised pyarrow/numpy over whole
parquet files; decoding seeks to 3 frames per episode and camera (a tqdm bar counts them).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import tempfile
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

ERROR, WARNING, NOTE = "error", "warning", "note"
CHECKS = ("metadata", "schema", "episodes", "values", "language", "videos", "task_spec")
LANGUAGE_KEYS = ("language_persistent", "language_events")
SIDECAR_EPISODES = "meta/lerobot_lang/episodes.jsonl"
VIDEO_TOLERANCE_S = 1e-4  # lerobot's default LeRobotDataset(tolerance_s=...)
TIMESTAMP_ATOL = 1e-4
MAX_FINDINGS_PER_KIND = 20  # a broken feature is reported for its first episodes, then counted


class CheckInputError(ValueError):
    """The path is not a dataset at all (no directory, no meta/info.json): a usage error."""


class DatasetCheckFailed(RuntimeError):
    """A builder's finished dataset failed the check, so it was not published (exit code 1)."""

    def __init__(self, report: CheckReport, out: Path):
        super().__init__(f"the built dataset failed lerobot-lang check, so nothing was written to {out}:\n"
                         + report.summary())
        self.report = report


def check_before_publish(dataset: Path, out: Path) -> None:
    """Every builder's last step (``dataset_builders.writer``): check the staged ``dataset``, no progress bar."""
    report = check_dataset(dataset, progress=False)
    if not report.ok:
        raise DatasetCheckFailed(report, out)


@dataclass(frozen=True)
class Finding:
    """One problem (or note) found in a dataset."""

    check: str  # one of CHECKS
    severity: str  # "error" fails the check, "warning" and "note" do not
    file: str  # path relative to the dataset root
    field: str  # column, feature or key inside ``file`` ("" for the whole file)
    message: str
    episode: int | None = None

    def line(self) -> str:
        where = f"{self.file}: {self.field}" if self.field else self.file
        episode = "" if self.episode is None else f" (episode {self.episode})"
        return f"{self.severity.upper():7} [{self.check}] {where}{episode}: {self.message}"


@dataclass
class CheckReport:
    """The outcome of :func:`check_dataset`."""

    root: Path
    repo_id: str
    episodes: int = 0
    frames: int = 0
    findings: list[Finding] = field(default_factory=list)
    checks_run: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.errors

    @property
    def errors(self) -> list[Finding]:
        return [f for f in self.findings if f.severity == ERROR]

    def to_json(self) -> str:
        return json.dumps(
            {
                "root": str(self.root),
                "repo_id": self.repo_id,
                "ok": self.ok,
                "episodes": self.episodes,
                "frames": self.frames,
                "checks_run": self.checks_run,
                "findings": [asdict(f) for f in self.findings],
            },
            indent=2,
        )

    def summary(self) -> str:
        verdict = "PASSED" if self.ok else f"FAILED with {len(self.errors)} error(s)"
        head = f"{self.repo_id} at {self.root}: {self.episodes} episodes, {self.frames} frames: {verdict}"
        lines = [head, f"checks: {', '.join(self.checks_run)}"]
        return "\n".join(lines + [f.line() for f in self.findings])


class _Collector:
    """Gathers findings; caps repeated (check, file, field, message-kind) findings."""

    def __init__(self, report: CheckReport):
        self.report = report
        self.counts: dict[tuple, int] = {}

    def add(self, check, severity, file, field_, message, episode=None, kind=None) -> None:
        key = (check, file, field_, kind or message)
        self.counts[key] = self.counts.get(key, 0) + 1
        if self.counts[key] <= MAX_FINDINGS_PER_KIND:
            self.report.findings.append(Finding(check, severity, str(file), field_, message, episode))

    def finish(self) -> None:
        for (check, file, field_, _), n in self.counts.items():
            if n > MAX_FINDINGS_PER_KIND:
                message = f"... and {n - MAX_FINDINGS_PER_KIND} more findings like the ones above"
                self.report.findings.append(Finding(check, NOTE, str(file), field_, message))


@dataclass
class _DataFile:
    """One data parquet file, with the per-row arrays every check needs."""

    relpath: str
    table: object  # pyarrow.Table
    episode_index: np.ndarray
    frame_index: np.ndarray
    timestamp: np.ndarray
    chunk_file: tuple[int, int]
    index: np.ndarray | None = None  # the global frame index column, when present


# ---------------------------------------------------------------- public API


def check_dataset(root: Path, *, repo_id: str | None = None, videos: bool = True, progress: bool = True) -> CheckReport:
    """Run every check on the dataset at ``root`` (see the module docstring).

    ``videos=False`` skips the decoding (the slow part); ``progress`` shows its tqdm bar.
    Raises :class:`CheckInputError` if ``root`` is not a dataset directory.
    """
    root = Path(root).expanduser().resolve()
    if not root.is_dir():
        raise CheckInputError(f"{root} is not a directory")
    if not (root / "meta" / "info.json").is_file():
        raise CheckInputError(f"{root} is not a LeRobot dataset: no meta/info.json")
    report = CheckReport(root=root, repo_id=repo_id or default_repo_id(root))
    out = _Collector(report)
    try:
        _run_checks(root, out, videos, progress)
    finally:
        out.finish()
    return report


def default_repo_id(root: Path) -> str:
    """The repo id the build recorded (``meta/lerobot_lang/build.json``), else ``local/<name>``."""
    build = Path(root) / "meta" / "lerobot_lang" / "build.json"
    if build.is_file():
        try:
            return str(json.loads(build.read_text(encoding="utf-8"))["repo_id"])
        except (ValueError, KeyError):
            pass
    return f"local/{Path(root).name}"


def _run_checks(root: Path, out: _Collector, videos: bool, progress: bool) -> None:
    meta = _check_metadata(root, out)
    out.report.checks_run.append("metadata")
    if meta is None:
        return
    info, episodes_meta, stats = meta
    files = _load_data_files(root, info, out)
    out.report.episodes, out.report.frames = len(episodes_meta["episode_index"]), sum(f.table.num_rows for f in files)
    _check_totals(info, out)
    for name, run in (
        ("schema", lambda: _check_schema(info, files, out)),
        ("episodes", lambda: _check_episodes(info, episodes_meta, files, out)),
        ("values", lambda: _check_values(info, stats, files, out)),
        ("language", lambda: _check_language(info, files, out)),
        ("videos", lambda: _check_videos(root, info, episodes_meta, files, out, progress) if videos else None),
        ("task_spec", lambda: _check_task_spec(root, episodes_meta, files, out)),
    ):
        if name == "videos" and not videos:
            out.add("videos", NOTE, "videos", "", "skipped (videos=False / --no-videos)")
            continue
        run()
        out.report.checks_run.append(name)


# ---------------------------------------------------------------- metadata


def _check_metadata(root: Path, out: _Collector):
    """(info, episodes metadata columns, stats), or None when the metadata cannot be read at all."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    from lerobot.datasets.io_utils import load_info, load_stats

    try:
        info = load_info(root)
    except (ValueError, TypeError, KeyError) as error:
        out.add("metadata", ERROR, "meta/info.json", "", f"lerobot cannot read it: {error}")
        return None
    stats = None
    try:
        stats = load_stats(root)
    except (ValueError, TypeError) as error:
        out.add("metadata", ERROR, "meta/stats.json", "", f"lerobot cannot read it: {error}")
    if stats is None and not (root / "meta" / "stats.json").is_file():
        out.add("metadata", ERROR, "meta/stats.json", "", "missing")
    if not (root / "meta" / "tasks.parquet").is_file():
        out.add("metadata", ERROR, "meta/tasks.parquet", "", "missing")
    paths = sorted((root / "meta" / "episodes").glob("*/*.parquet"))
    if not paths:
        out.add("metadata", ERROR, "meta/episodes", "", "no episode metadata parquet files")
        return None
    tables = []
    for path in paths:
        table = pq.read_table(path)
        tables.append(table.select([c for c in table.column_names if not c.startswith("stats/")]))
    episodes = pa.concat_tables(tables, promote_options="permissive").to_pydict()
    needed = ("episode_index", "length", "dataset_from_index", "dataset_to_index", "data/chunk_index", "data/file_index")
    missing = [c for c in needed if c not in episodes]
    if missing:
        out.add("metadata", ERROR, _rel(root, paths[0]), ", ".join(missing), "missing episode metadata columns")
        return None
    episodes["_file"] = [_rel(root, p) for p, t in zip(paths, tables, strict=True) for _ in range(t.num_rows)]
    return info, episodes, stats or {}


def _check_totals(info, out: _Collector) -> None:
    report = out.report
    for name, actual in (("total_episodes", report.episodes), ("total_frames", report.frames)):
        if getattr(info, name) != actual:
            out.add("metadata", ERROR, "meta/info.json", name, f"says {getattr(info, name)}, the dataset has {actual}")


def _load_data_files(root: Path, info, out: _Collector) -> list[_DataFile]:
    import pyarrow.parquet as pq

    files = []
    for path in sorted((root / "data").glob("*/*.parquet")):
        relpath = _rel(root, path)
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
            files.append(_DataFile(relpath, table, chunk_file=_chunk_file(path), index=index, **columns))
    if not files:
        out.add("schema", ERROR, "data", "", "no readable data parquet files")
    return files


def _chunk_file(path: Path) -> tuple[int, int]:
    """(chunk index, file index) from ``data/chunk-XXX/file-YYY.parquet``."""
    try:
        return int(path.parent.name.split("-")[-1]), int(path.stem.split("-")[-1])
    except ValueError:
        return (-1, -1)


def _rel(root: Path, path: Path) -> str:
    return path.relative_to(root).as_posix()


# ---------------------------------------------------------------- schema


def _check_schema(info, files: list[_DataFile], out: _Collector) -> None:
    expected = {k: spec for k, spec in info.features.items() if spec["dtype"] != "video"}
    for data in files:
        columns = set(data.table.column_names)
        for key in sorted(set(expected) - columns):
            out.add("schema", ERROR, data.relpath, key, "feature of meta/info.json missing from the parquet")
        for key in sorted(columns - set(expected)):
            out.add("schema", ERROR, data.relpath, key, "column not declared in meta/info.json features")
        for key in sorted(set(expected) & columns):
            spec = expected[key]
            if spec["dtype"] in ("language", "image"):
                _check_cast(data, key, spec, out)
            else:
                _check_numeric_column(data, key, spec, out)


def _check_numeric_column(data: _DataFile, key: str, spec: dict, out: _Collector) -> None:
    """Leaf dtype and (from the list lengths) shape of one feature column."""
    import pyarrow.compute as pc

    array = _storage(data.table.column(key).combine_chunks())
    shape = [int(n) for n in spec["shape"]]
    if shape == [1] and not _is_list(array.type):
        shape = []  # scalars (timestamp, index, ...) are stored flat
    stored_shape = []
    for level, size in enumerate(shape):
        if not _is_list(array.type):
            break
        lengths = pc.list_value_length(array).to_numpy(zero_copy_only=False)
        if array.null_count or (lengths != size).any():
            bad = np.flatnonzero(lengths != size) if not array.null_count else np.flatnonzero(array.is_null())
            row = int(bad[0])
            out.add("schema", ERROR, data.relpath, key,
                    f"rows of shape {shape} expected: row {row} has {lengths[row]} values at level {level} "
                    f"({len(bad)} bad rows)", episode=int(data.episode_index[row]))
            return
        stored_shape.append(size)
        array = array.flatten()
    if _is_list(array.type) or len(stored_shape) != len(shape):
        out.add("schema", ERROR, data.relpath, key, f"stored as {data.table.schema.field(key).type}, "
                f"meta/info.json says shape {list(spec['shape'])}")
        return
    try:
        stored = np.dtype(array.type.to_pandas_dtype()).name
    except NotImplementedError:
        stored = str(array.type)
    if stored != spec["dtype"] and not (spec["dtype"] == "string" and stored == "object"):
        out.add("schema", ERROR, data.relpath, key,
                f"dtype is {array.type} in the parquet, meta/info.json says {spec['dtype']}")


def _check_cast(data: _DataFile, key: str, spec: dict, out: _Collector) -> None:
    """Language and image columns must cast to lerobot's feature, as ``datasets`` casts them on loading.

    (lerobot's own language writer leaves null, float64 and struct children that only this cast
    normalises; images are ``{bytes, path}`` structs.)
    """
    from datasets.table import table_cast
    from lerobot.datasets.feature_utils import get_hf_features_from_features

    schema = get_hf_features_from_features({key: spec}).arrow_schema
    try:
        table_cast(data.table.select([key]), schema)
    except (ValueError, TypeError, NotImplementedError) as error:
        out.add("schema", ERROR, data.relpath, key, f"{data.table.schema.field(key).type} does not cast to "
                f"lerobot's {spec['dtype']} feature: {str(error).splitlines()[0]}")


def _storage(array):
    import pyarrow as pa

    return array.storage if isinstance(array.type, pa.ExtensionType) else array


def _is_list(type_) -> bool:
    import pyarrow as pa

    return pa.types.is_list(type_) or pa.types.is_fixed_size_list(type_) or pa.types.is_large_list(type_)


# ---------------------------------------------------------------- episodes


def _check_episodes(info, meta: dict, files: list[_DataFile], out: _Collector) -> None:
    """Each meta/episodes row against the data rows it points to."""
    by_file = {data.chunk_file: data for data in files}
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
        late = np.abs(timestamp - frame_index / info.fps) > TIMESTAMP_ATOL
        if late.any():
            frame = int(np.flatnonzero(late)[0])
            out.add("episodes", ERROR, data.relpath, "timestamp", f"frame {frame} is at {timestamp[frame]:.6f}s, "
                    f"expected frame_index / fps = {frame / info.fps:.6f}s", episode=episode)


# ---------------------------------------------------------------- values


def _check_values(info, stats: dict, files: list[_DataFile], out: _Collector) -> None:
    """NaN/inf in float features, and values outside the stats' min/max."""
    from lerobot.utils.constants import DEFAULT_FEATURES

    for data in files:
        for key, spec in info.features.items():
            if spec["dtype"] in ("video", "image", "language", "string") or key not in data.table.column_names:
                continue
            values = _numeric_rows(data.table.column(key), len(data.episode_index))
            if values is None:
                continue  # a shape problem, reported by the schema check
            if np.issubdtype(values.dtype, np.floating):
                bad_rows = ~np.isfinite(values).all(axis=1)
                for row in _first_row_per_episode(bad_rows, data.episode_index):
                    out.add("values", ERROR, data.relpath, key, f"NaN or inf at frame {data.frame_index[row]} "
                            f"({int(bad_rows.sum())} bad rows in this file)", episode=int(data.episode_index[row]),
                            kind="nonfinite")
            # Not lerobot's bookkeeping columns (index, episode_index, ...): aggregate_datasets keeps
            # their per-shard stats (episode_index max 299 in a merged 600-episode build), and no
            # policy normalises with them.
            if key not in DEFAULT_FEATURES and key in stats and "min" in stats[key] and "max" in stats[key]:
                _check_range(data, key, tuple(spec["shape"]), values, stats[key], out)


def _numeric_rows(column, n_rows: int) -> np.ndarray | None:
    """The column as a (rows, values per row) array, or None if it is not rectangular."""
    array = _storage(column.combine_chunks())
    while _is_list(array.type):
        array = array.flatten()
    flat = array.to_numpy(zero_copy_only=False)
    if n_rows == 0 or flat.size % n_rows or flat.dtype == object:
        return None
    return flat.reshape(n_rows, -1)


def _check_range(data: _DataFile, key: str, shape, values: np.ndarray, stats: dict, out: _Collector) -> None:
    """Values within the stats' min/max (lerobot reduces stats of (N, K) features to (K,): broadcast)."""
    try:
        low, high = (np.broadcast_to(np.asarray(stats[k], dtype=np.float64), shape).reshape(-1) for k in ("min", "max"))
    except ValueError:
        out.add("values", ERROR, "meta/stats.json", f"{key}.min/max",
                f"has shape {np.shape(stats['min'])}, which does not fit the feature's shape {list(shape)}")
        return
    if low.size != values.shape[1]:
        return  # a shape problem, reported by the schema check
    tol = 1e-6 * np.maximum(1.0, np.maximum(np.abs(low), np.abs(high)))
    with np.errstate(invalid="ignore"):
        outside = (values < low - tol) | (values > high + tol)
    bad_rows = outside.any(axis=1)
    for row in _first_row_per_episode(bad_rows, data.episode_index):
        dim = int(np.flatnonzero(outside[row])[0])
        out.add("values", ERROR, data.relpath, key,
                f"value {values[row, dim]:.6g} (flat dimension {dim}) at frame {data.frame_index[row]} is outside "
                f"meta/stats.json [{low[dim]:.6g}, {high[dim]:.6g}] ({int(bad_rows.sum())} rows out of range "
                "in this file)", episode=int(data.episode_index[row]), kind="range")


def _first_row_per_episode(bad_rows: np.ndarray, episode_index: np.ndarray) -> list[int]:
    rows = np.flatnonzero(bad_rows)
    _, first = np.unique(episode_index[rows], return_index=True)
    return [int(rows[i]) for i in first]


def _episode_slices(data: _DataFile) -> Iterator[tuple[int, int, int]]:
    """(episode, first row, end row) of each run of equal episode_index in the file."""
    starts = np.flatnonzero(np.diff(data.episode_index, prepend=data.episode_index[:1] - 1))
    ends = np.append(starts[1:], len(data.episode_index))
    for start, end in zip(starts, ends, strict=True):
        yield int(data.episode_index[start]), int(start), int(end)


# ---------------------------------------------------------------- language


def _check_language(info, files: list[_DataFile], out: _Collector) -> None:
    """lerobot's annotation row checks and ``StagingValidator`` on the rows as stored."""
    from lerobot.annotations.steerable_pipeline.reader import EpisodeRecord
    from lerobot.annotations.steerable_pipeline.staging import EpisodeStaging
    from lerobot.annotations.steerable_pipeline.validator import StagingValidator

    declared = [k for k in LANGUAGE_KEYS if k in info.features]
    if not declared:
        out.add("language", NOTE, "meta/info.json", "features", "no language columns: nothing to check")
        return
    cameras = tuple(k for k, spec in info.features.items() if spec["dtype"] == "video")
    validator = StagingValidator(dataset_camera_keys=cameras)
    with tempfile.TemporaryDirectory(prefix="lerobot_lang_check_") as staging_dir:
        for data in files:
            if not all(k in data.table.column_names for k in declared):
                continue  # reported by the schema check
            records = []
            for episode, start, end in _episode_slices(data):
                persistent, events = _episode_language(data, start, end, out, episode)
                staging = EpisodeStaging(Path(staging_dir), episode)
                staging.write("plan", persistent)
                staging.write("interjections", events)
                records.append(EpisodeRecord(episode, "", tuple(float(t) for t in data.timestamp[start:end]),
                                             tuple(int(i) for i in data.frame_index[start:end]), Path(data.relpath),
                                             start, end - start))
            result = validator.validate(records, Path(staging_dir))
            for message in result.errors:
                out.add("language", ERROR, data.relpath, "language_persistent/language_events",
                        f"lerobot's StagingValidator: {message}", episode=_episode_of(message), kind="validator")
            for message in result.warnings:
                out.add("language", WARNING, data.relpath, "language_persistent/language_events",
                        f"lerobot's StagingValidator: {message}", episode=_episode_of(message), kind="validator")


def _episode_language(data: _DataFile, start: int, end: int, out: _Collector, episode: int):
    """(persistent rows, event rows with their frame's timestamp) of one episode; row checks on the way."""
    import pyarrow.compute as pc

    persistent, events = [], []
    if "language_persistent" in data.table.column_names:
        column = data.table.column("language_persistent").slice(start, end - start).combine_chunks()
        first = column.slice(0, 1)
        if not column.equals(first.take(np.zeros(len(column), dtype=np.int64))):
            out.add("language", ERROR, data.relpath, "language_persistent",
                    "the persistent rows differ between frames of the episode (lerobot's writer broadcasts one "
                    "slice to every frame)", episode=episode)
        persistent = [row for row in (first.to_pylist()[0] or [])]
        _check_rows(persistent, "persistent", data, out, episode)
    if "language_events" in data.table.column_names:
        column = data.table.column("language_events").slice(start, end - start).combine_chunks()
        lengths = pc.list_value_length(column).to_numpy(zero_copy_only=False)
        for offset in np.flatnonzero(np.nan_to_num(lengths, nan=0) > 0):
            frame_rows = column.slice(int(offset), 1).to_pylist()[0]
            _check_rows(frame_rows, "events", data, out, episode)
            events += [{**row, "timestamp": float(data.timestamp[start + offset])} for row in frame_rows]
    return persistent, events


def _check_rows(rows: list[dict], column: str, data: _DataFile, out: _Collector, episode: int) -> None:
    """Each row through lerobot's annotation writer checks (the writer refuses rows that fail them)."""
    # lerobot 0.6.1 keeps these in its annotation writer module (no public alias); they are the
    # checks LanguageColumnsWriter applies to every staged row before writing it.
    from lerobot.annotations.steerable_pipeline import writer as lerobot_writer

    normalize = lerobot_writer._normalize_persistent_row if column == "persistent" else lerobot_writer._normalize_event_row
    for row in rows:
        row = _decoded_tool_calls(row)
        try:
            lerobot_writer._validate_atom_invariants(row)
            lerobot_writer._validate_speech_atom(row)
            normalize(row)
        except (ValueError, KeyError, TypeError) as error:
            out.add("language", ERROR, data.relpath, f"language_{column}", f"invalid row: {error}",
                    episode=episode, kind="row")


def _decoded_tool_calls(row: dict) -> dict:
    """Tool calls read back from an arrow JSON column are strings; the checks want dicts."""
    calls = row.get("tool_calls")
    if calls and any(isinstance(c, str) for c in calls):
        try:
            return {**row, "tool_calls": [json.loads(c) if isinstance(c, str) else c for c in calls]}
        except ValueError:
            return row
    return row


def _episode_of(message: str) -> int | None:
    head = message.partition(" ")[0].partition(":")[0]
    return int(head[3:]) if head.startswith("ep=") and head[3:].isdigit() else None


# ---------------------------------------------------------------- videos


def _check_videos(root: Path, info, meta: dict, files: list[_DataFile], out: _Collector, progress: bool) -> None:
    """Decode the first, middle and last frame of every episode and camera with lerobot's pyav decoder."""
    from tqdm import tqdm

    cameras = [k for k, spec in info.features.items() if spec["dtype"] == "video"]
    if not cameras:
        return
    jobs = [(i, camera) for i in range(len(meta["episode_index"])) for camera in cameras]
    with _one_torch_thread():
        for i, camera in tqdm(jobs, desc="decoding videos", unit="video", disable=not progress, leave=False):
            _check_episode_video(root, info, meta, i, camera, out)


@contextlib.contextmanager
def _one_torch_thread() -> Iterator[None]:
    """decode_video_frames makes tiny torch tensors; torch's thread pool made each call 5x slower here.

    (2-core CPU, 94k-frame AV1 file: 0.10 s -> 0.019 s per call, mostly in ``Tensor.contiguous``.)
    """
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def _check_episode_video(root: Path, info, meta: dict, i: int, camera: str, out: _Collector) -> None:
    """Decode one episode's first, middle and last frame of ``camera``."""
    from lerobot.datasets.video_utils import decode_video_frames

    episode, length = meta["episode_index"][i], meta["length"][i]
    columns = [f"videos/{camera}/{name}" for name in ("chunk_index", "file_index", "from_timestamp")]
    if any(c not in meta for c in columns):
        out.add("videos", ERROR, meta["_file"][i], f"videos/{camera}/*", "missing video location columns",
                episode=episode, kind="columns")
        return
    chunk, file_index, from_ts = (meta[c][i] for c in columns)
    relpath = info.video_path.format(video_key=camera, chunk_index=chunk, file_index=file_index)
    if not (root / relpath).is_file():
        out.add("videos", ERROR, relpath, camera, "video file missing", episode=episode, kind="missing")
        return
    height, width, channels = info.features[camera]["shape"]
    for frame in sorted({0, length // 2, max(length - 1, 0)}):
        timestamp = from_ts + frame / info.fps
        try:  # one call per frame: each seeks to its own keyframe (one call for all would decode the episode)
            decoded = decode_video_frames(root / relpath, [timestamp], VIDEO_TOLERANCE_S, backend="pyav",
                                          return_uint8=True)
        except Exception as error:  # noqa: BLE001 - PyAV/FFmpeg raise many types; all mean "does not decode"
            message = str(error).splitlines()[0] if str(error) else type(error).__name__
            out.add("videos", ERROR, relpath, camera, f"frame {frame} (t={timestamp:.4f}s) does not decode: "
                    f"{type(error).__name__}: {message}", episode=episode, kind="decode")
            return
        if tuple(decoded.shape[1:]) != (channels, height, width):
            out.add("videos", ERROR, relpath, camera, f"decodes to {tuple(decoded.shape[1:])} (C, H, W), "
                    f"meta/info.json says {(channels, height, width)}", episode=episode, kind="shape")
            return


# ---------------------------------------------------------------- task spec


def _check_task_spec(root: Path, meta: dict, files: list[_DataFile], out: _Collector) -> None:
    """Our builders' sidecar: each sentence, paraphrase and interjection parses to the recorded spec."""
    path = root / SIDECAR_EPISODES
    if not path.is_file():
        out.add("task_spec", NOTE, SIDECAR_EPISODES, "", "no sidecar (not built by lerobot-lang): check skipped")
        return
    try:
        entries = [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]
    except ValueError as error:
        out.add("task_spec", ERROR, SIDECAR_EPISODES, "", f"not JSON lines: {error}")
        return
    lengths = dict(zip(meta["episode_index"], meta["length"], strict=True))
    tasks = dict(zip(meta["episode_index"], meta.get("tasks", [None] * len(lengths)), strict=True))
    task_aug = _task_aug_rows(files)
    if len(entries) != len(lengths):
        out.add("task_spec", ERROR, SIDECAR_EPISODES, "", f"{len(entries)} entries for {len(lengths)} episodes")
    for entry in entries:
        episode = entry.get("episode_index")
        if episode not in lengths:
            out.add("task_spec", ERROR, SIDECAR_EPISODES, "episode_index", f"{episode} is not an episode of the "
                    "dataset", episode=episode)
            continue
        if entry.get("length") != lengths[episode]:
            out.add("task_spec", ERROR, SIDECAR_EPISODES, "length", f"says {entry.get('length')}, meta/episodes "
                    f"says {lengths[episode]}", episode=episode)
        if tasks[episode] is not None and entry.get("task") not in tasks[episode]:
            out.add("task_spec", ERROR, SIDECAR_EPISODES, "task", f"{entry.get('task')!r} is not the episode's "
                    f"task in meta/episodes {tasks[episode]}", episode=episode)
        _check_entry_sentences(entry, task_aug.get(episode), out)


def _task_aug_rows(files: list[_DataFile]) -> dict[int, list[str]]:
    """Each episode's ``task_aug`` row contents (from its first frame's persistent rows)."""
    out = {}
    for data in files:
        if "language_persistent" not in data.table.column_names:
            continue
        for episode, start, _ in _episode_slices(data):
            rows = data.table.column("language_persistent").slice(start, 1).to_pylist()[0] or []
            out[episode] = [r.get("content") for r in rows if r.get("style") == "task_aug"]
    return out


def _check_entry_sentences(entry: dict, task_aug: list[str] | None, out: _Collector) -> None:
    from lerobot_lang.language.catalog import ObjectSpec
    from lerobot_lang.language.parser import parse_command

    episode, spec = entry.get("episode_index"), entry.get("spec") or {}
    if not isinstance(spec.get("scene"), list) or "target_index" not in spec:
        out.add("task_spec", NOTE, SIDECAR_EPISODES, "spec", "no scene/target_index in the spec: sentences not "
                "resolved", episode=episode, kind="no_scene")
        return
    try:
        scene = [ObjectSpec(o["kind"], o["color"], o.get("size"), o.get("shape")) for o in spec["scene"]]
    except (KeyError, TypeError) as error:
        out.add("task_spec", ERROR, SIDECAR_EPISODES, "spec.scene", f"malformed object: {error}", episode=episode)
        return
    expected = (spec.get("action"), spec.get("target_index"), spec.get("bowl_index"), spec.get("amount"))
    # A recorded human sentence (e.g. LP's `voice`) that the builder already reported as read
    # differently from the recorded target stays a warning here: the data is kept, not rejected.
    task_severity = WARNING if (entry.get("info") or {}).get("warnings") else ERROR
    sentences = [("task", entry.get("task"))]
    sentences += [("task_aug row", text) for text in (task_aug if task_aug is not None else entry.get("task_aug", []))]
    for field_, sentence in sentences:
        severity = task_severity
        try:
            parsed = parse_command(sentence or "", scene)
        except ValueError as error:
            out.add("task_spec", severity, SIDECAR_EPISODES, field_, f"{sentence!r} does not parse: {error}",
                    episode=episode)
            continue
        got = (parsed.action, parsed.target_index, parsed.bowl_index, parsed.amount)
        if got != expected:
            out.add("task_spec", severity, SIDECAR_EPISODES, field_, f"{sentence!r} means (action, target_index, "
                    f"bowl_index, amount) = {got}, the spec says {expected}", episode=episode)
    for interjection in entry.get("interjections", []):
        _check_interjection(interjection.get("text", ""), scene, expected, episode, out)


def _check_interjection(text: str, scene, expected: tuple, episode: int, out: _Collector) -> None:
    """A counter-order keeps the action and names another object (its new spec is not recorded)."""
    from lerobot_lang.language.parser import parse_command

    try:
        parsed = parse_command(text, scene)
    except ValueError as error:
        out.add("task_spec", ERROR, SIDECAR_EPISODES, "interjections", f"{text!r} does not parse: {error}",
                episode=episode)
        return
    targets = (parsed.target_index, parsed.bowl_index)
    if parsed.action != expected[0] or not parsed.is_interjection or targets == expected[1:3]:
        out.add("task_spec", ERROR, SIDECAR_EPISODES, "interjections", f"{text!r} should be a counter-order "
                f"(no/wait/instead) for another {expected[0]} target; it parses to {parsed}", episode=episode)


# ---------------------------------------------------------------- CLI


CHECK_EXAMPLES = """\
examples:
  lerobot-lang check --root data/tabletop_pick
  lerobot-lang check --root data/tabletop_pick --json > check.json
  lerobot-lang check --root ~/.cache/huggingface/lerobot/user/ds --repo-id user/ds --no-videos

checks: metadata, schema (dtypes and shapes of info.json vs the parquet), episodes (lengths and
indices vs the data rows), values (NaN/inf, stats.json min/max), language (lerobot's annotation
validators), videos (first, middle, last frame of each episode decode with pyav), task_spec (the
sentence and paraphrases parse to the recorded spec; datasets built by lerobot-lang only).
Exit code 0: passed, 1: an error was found, 2: bad input (no such dataset).
"""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "check",
        help="check a LeRobot dataset: schema, episodes, values, language, videos, task spec",
        description="Check that a LeRobot v3.0 dataset directory is complete and consistent; print its findings.",
        epilog=CHECK_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--root", required=True, type=Path, metavar="DS", help="the dataset directory")
    parser.add_argument("--repo-id", metavar="ID", help="repo id to report (default: the build's, else local/<name>)")
    parser.add_argument("--json", action="store_true", help="print the report as JSON on stdout")
    parser.add_argument("--no-videos", action="store_true", help="skip decoding the videos (the slow part)")
    parser.set_defaults(run=run_check)


def run_check(args: argparse.Namespace) -> int:
    from lerobot_lang.cli import UsageError

    try:
        report = check_dataset(args.root, repo_id=args.repo_id, videos=not args.no_videos)
    except CheckInputError as error:
        raise UsageError(error) from error
    print(report.to_json() if args.json else report.summary())
    return 0 if report.ok else 1
