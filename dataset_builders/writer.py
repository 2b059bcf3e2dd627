"""The one writer every dataset builder shares: EpisodeRecords -> one LeRobot v3.0 dataset.

What a build leaves at OUT: lerobot's own layout (``meta/info.json``, ``stats.json``,
``tasks.parquet``, ``episodes/``; ``data/chunk-*/file-*.parquet`` with the frames and lerobot's
``language_persistent`` / ``language_events`` columns; ``videos/observation.images.<cam>/...``), plus
our sidecar with one task-spec entry per episode, the build record (with the sidecar's
``format_version``) and the files stored once per episode (a :class:`RecordWithFiles`' ``files``,
e.g. LanguagePolicies' single image). The sidecar's layout, and why it is a sidecar, is
:mod:`lerobot_lang.sidecar`'s business.

Every frame also gets its episode's uid in the int64 column ``episode_uid``
(:data:`lerobot_lang.sidecar.EPISODE_UID_FEATURE`; a content hash, recorded in the entry too), so
that ``lerobot-lang check`` and ``lerobot-lang repair`` can map the episodes of a copy edited by
lerobot's tools back to their entries. Numeric features are 1-D (``observation.objects`` is
float32[30], one name per field): lerobot 0.6.1's ``lerobot-edit-dataset`` ``delete_episodes``,
``split`` and ``merge`` fail on >=2-D numeric features (pandas cannot filter or re-encode
``datasets``' ArrayND columns); with 1-D features they, ``info`` and ``remove_feature`` all work,
and shards merge with lerobot's ``aggregate_datasets`` as is. ``lerobot-dataset-viz`` fails on any
dataset with language columns (torch's default_collate); visualise a ``remove_feature`` copy without them.

Language columns are lerobot's (``lerobot.datasets.language``), written the way ``lerobot-annotate``
writes them: rows are staged with ``EpisodeStaging``, checked with ``StagingValidator`` and written
by ``LanguageColumnsWriter`` + ``Executor._ensure_annotation_metadata_in_info``. Per episode:
``task_aug`` rows (role user, the task first, then its paraphrases), ``subtask`` rows (role
assistant, at each phase's first frame), ``plan`` rows (the remaining subtasks, at t=0 and at
every interjection: lerobot's validator requires that refresh), and for each interjection an
``interjection`` event (role user) paired with a ``say`` speech atom (lerobot requires the pair).
A frame's ``task`` (lerobot's per-frame ``task_index``) is the instruction in force there: the
episode's task, and from an interjection's frame on the interjection's text, so an episode with a
counter-order lists both in ``meta/episodes``' ``tasks`` and a policy that reads ``task`` is told
the command its actions follow.

Atomic output: a build happens in ``.<OUT name>.partial-<pid>/`` next to OUT and is renamed to OUT
only when complete. A killed build leaves only that hidden folder, which the next build into the
same OUT removes (after restoring an old dataset it had moved aside, if it died mid-swap).

Video codec (``video_codec=None``): libsvtav1, lerobot's default and the faster encoder here
(2-core CPU, 1748 expert frames at 128x128: 6.1-6.5 s vs 7.6-8.6 s for h264; decoding with pyav
took the same 7-8 s for both), except when a camera is under 32 px tall: SVT-AV1 then kills the
process with SIGFPE (seen at 16x16 and 24x24), so those datasets use h264. ``info.json`` records the
codec. Frames go to lerobot's streaming encoder (faster than its PNG-then-encode path) with a queue
that holds a whole episode: the encoder drops frames, with only a warning, when its queue is full,
and with lerobot's default of 30 frames it did so on the first expert build.

Quiet builds: a build prints only its progress bars and summary. :func:`quiet_build` mutes
FFmpeg's log lines (libx264's stats, the mp4 muxer's "second pass"), SVT-AV1's banner and the
``Map`` progress bars of ``datasets`` while a build runs.
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import io
import itertools
import json
import os
import platform
import shutil
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence, Sized
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from datasets.features.features import require_storage_embed
from lerobot.annotations.steerable_pipeline.executor import Executor
from lerobot.annotations.steerable_pipeline.reader import iter_episodes
from lerobot.annotations.steerable_pipeline.staging import EpisodeStaging
from lerobot.annotations.steerable_pipeline.validator import StagingValidator
from lerobot.annotations.steerable_pipeline.writer import (
    LanguageColumnsWriter,
    speech_atom,
)
from lerobot.configs.video import RGBEncoderConfig
from lerobot.datasets import dataset_writer as lerobot_dataset_writer
from lerobot.datasets.aggregate import aggregate_datasets
from lerobot.datasets.feature_utils import get_hf_features_from_features
from lerobot.datasets.io_utils import load_info, write_table_one_row_group_per_episode
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from tqdm import tqdm

from dataset_builders import IMAGE_STORAGES
from lerobot_lang import sidecar
from lerobot_lang.envs.episode import EpisodeRecord
from lerobot_lang.image_embedding import (
    random_table_fingerprints,
    skip_no_op_image_embedding,
)
from lerobot_lang.policies.common.constants import (
    OBJECT_ROW_DIM,
    OBS_OBJECTS,
    object_feature_names,
    objects_shape_problem,
)
from lerobot_lang.publish import prepare_output, publish, workspace_for

DEFAULT_ROBOT_TYPE = "ur5_lang_tabletop"
AV1_MIN_HEIGHT = 32
MAX_EPISODE_FRAMES = 100_000  # the streaming encoder's queue size: no episode may overflow it
STATE_NAMES = ["j1", "j2", "j3", "j4", "j5", "j6", "gripper"]
OBJECT_FIELDS = object_feature_names()  # row0.class_id, row0.ymin, ..., row5.xmax
IMAGE_PREFIX = "observation.images."
VERSIONED_PACKAGES = ("lerobot_policy_lang", "lerobot", "mujoco", "numpy", "torch", "av", "pyarrow")
RecordsFactory = Callable[[Sequence[int]], Iterable[EpisodeRecord]]
MERGE_BARS = ("Validate all meta data:", "Copy data and videos:")  # aggregate_datasets' tqdm bars


@dataclass(frozen=True)
class WriteOptions:
    """How frames are written; shared by the in-process and the sharded paths."""

    repo_id: str
    fps: int
    features: dict | None
    robot_type: str
    video_codec: str | None
    image_storage: str = "video"


@dataclass
class RecordWithFiles(EpisodeRecord):
    """An :class:`EpisodeRecord` plus files stored once for the episode in the sidecar's ``episode_files/`` folder.

    ``files`` maps a relative POSIX path (unique in the dataset, no ``..``) to the file's bytes.
    """

    files: dict[str, bytes] = field(default_factory=dict)


# ---------------------------------------------------------------- public API


def features_from_record(record: EpisodeRecord, image_storage: str = "video") -> dict:
    """lerobot feature specs for the frame arrays of ``record``: images become ``video`` features, or
    lerobot's ``image`` features (PNGs in the parquet) with ``image_storage="png"``."""
    if image_storage not in IMAGE_STORAGES:
        raise ValueError(f"image_storage must be one of {IMAGE_STORAGES}, got {image_storage!r}")
    image_dtype = "video" if image_storage == "video" else "image"
    features = {}
    for key, array in record.frames.items():
        shape = tuple(int(n) for n in array.shape[1:])
        if key == OBS_OBJECTS and (problem := objects_shape_problem(shape)):
            raise ValueError(problem)
        if key.startswith(IMAGE_PREFIX):
            features[key] = {"dtype": image_dtype, "shape": shape, "names": ["height", "width", "channels"]}
        else:
            features[key] = {"dtype": str(array.dtype), "shape": shape, "names": _default_names(key, shape)}
    return features


def default_video_codec(features: dict) -> str:
    """libsvtav1 (faster here), or h264 if a camera is under ``AV1_MIN_HEIGHT`` px tall (SVT-AV1 crashes)."""
    heights = [spec["shape"][0] for spec in features.values() if spec["dtype"] == "video"]
    return "h264" if any(height < AV1_MIN_HEIGHT for height in heights) else "libsvtav1"


def write_dataset(
    records: Iterable[EpisodeRecord],
    out: Path,
    *,
    repo_id: str,
    fps: int,
    build_command: str,
    features: dict | None = None,
    robot_type: str = DEFAULT_ROBOT_TYPE,
    overwrite: bool = False,
    video_codec: str | None = None,
    build_info: dict | None = None,
    image_storage: str = "video",
) -> Path:
    """Write ``records`` (in order: episode i = i-th record) as one LeRobot dataset at ``out``.

    ``features`` defaults to :func:`features_from_record` of the first record; ``video_codec`` to
    :func:`default_video_codec`. ``build_info`` is merged into the sidecar's build record.
    ``image_storage`` (:data:`dataset_builders.IMAGE_STORAGES`) applies to features made from the records.
    Returns the resolved ``out``.
    """
    options = WriteOptions(repo_id, fps, features, robot_type, video_codec, image_storage)
    return write_in_process(records, prepare_output(out, overwrite), options, build_command, overwrite, build_info)


def write_in_process(records: Iterable[EpisodeRecord], out: Path, options: WriteOptions, build_command: str,
                     overwrite: bool, build_info: dict | None) -> Path:
    """:func:`write_dataset` once ``out`` is prepared (:func:`lerobot_lang.publish.prepare_output`)."""
    with quiet_build(), workspace_for(out) as workspace:
        dataset = workspace / "dataset"
        entries = write_frames(records, dataset, options)
        finish_dataset(dataset, entries, workspace, build_record(options, build_command, build_info, entries))
        publish(dataset, out, workspace, overwrite)
    return out


# ---------------------------------------------------------------- frames


@contextlib.contextmanager
def quiet_build() -> Iterator[None]:
    """Mute the encoders' and ``datasets``' terminal output for the duration of a build.

    * FFmpeg: lerobot's encoder thread calls ``av.logging.restore_default_callback()`` after each
      episode, which reinstalls FFmpeg's own printing callback, so PyAV's ``set_level`` does not
      stick; that callback filters on libav's level, set here to ERROR and back to FFmpeg's
      default (INFO) afterwards (PyAV cannot read the previous level).
    * SVT-AV1 prints its banner itself, filtered by the ``SVT_LOG`` variable it reads at each
      encoder start (1 = errors only); an ``SVT_LOG`` already set is kept.
    * ``datasets`` shows a ``Map`` bar in every ``save_episode``.
    """
    import av
    from datasets.utils import logging as datasets_logging

    svt_log = os.environ.get("SVT_LOG")
    bars = datasets_logging.is_progress_bar_enabled()
    os.environ.setdefault("SVT_LOG", "1")
    av.logging.set_libav_level(av.logging.ERROR)
    datasets_logging.disable_progress_bar()
    try:
        yield
    finally:
        av.logging.set_libav_level(av.logging.INFO)
        if svt_log is None:
            os.environ.pop("SVT_LOG", None)
        if bars:
            datasets_logging.enable_progress_bar()


@contextlib.contextmanager
def _without_progress_bars(descs: Sequence[str]) -> Iterator[None]:
    """Capture stderr; pass on all of it but the lines of the tqdm bars named ``descs``."""
    captured = io.StringIO()
    try:
        with contextlib.redirect_stderr(captured):
            yield
    finally:
        lines = captured.getvalue().replace("\r", "\n").splitlines(keepends=True)
        sys.stderr.write("".join(line for line in lines if line.strip() and not line.lstrip().startswith(descs)))


def _default_names(key: str, shape: tuple[int, ...]) -> list[str] | None:
    if key in ("observation.state", "action") and shape == (len(STATE_NAMES),):
        return list(STATE_NAMES)
    if key == OBS_OBJECTS and len(shape) == 1 and shape[0] % OBJECT_ROW_DIM == 0:
        return object_feature_names(shape[0] // OBJECT_ROW_DIM)
    return None


def write_frames(
    records: Iterable[EpisodeRecord],
    root: Path,
    options: WriteOptions,
    *,
    desc: str = "episodes",
    position: int = 0,
    total: int | None = None,
) -> list[dict]:
    """Write the frames of ``records`` with lerobot's recorder; return their sidecar entries."""
    if total is None and isinstance(records, Sized):
        total = len(records)
    records = iter(records)
    first = next(records, None)
    if first is None:
        raise ValueError(f"no episodes to write into {root}")
    features = options.features or features_from_record(first, options.image_storage)
    if sidecar.EPISODE_UID_FEATURE in features:
        raise ValueError(f"{sidecar.EPISODE_UID_FEATURE!r} is the writer's own column; records may not have it")
    dataset = LeRobotDataset.create(
        repo_id=options.repo_id,
        fps=options.fps,
        features={**features, sidecar.EPISODE_UID_FEATURE: dict(sidecar.EPISODE_UID_SPEC)},
        root=root,
        robot_type=options.robot_type,
        use_videos=any(spec["dtype"] == "video" for spec in features.values()),
        video_backend="pyav",
        rgb_encoder=RGBEncoderConfig(vcodec=options.video_codec or default_video_codec(features)),
        streaming_encoding=True,
        encoder_queue_maxsize=MAX_EPISODE_FRAMES,
    )
    entries = []
    bar = tqdm(desc=desc, total=total, unit="ep", position=position)
    with _lerobot_writer_fast_paths(dataset):
        try:
            for index, record in enumerate(itertools.chain([first], records)):
                _check_record(record, features, index)
                entry = _episode_entry(record, index)
                _add_episode(dataset, record, entry["uid"])
                _write_episode_files(root, record, index)
                entries.append(entry)
                bar.update()
        except BaseException:
            if dataset.has_pending_frames():
                dataset.clear_episode_buffer()
            raise
        finally:
            bar.close()
            dataset.finalize()
    return entries


@contextlib.contextmanager
def _lerobot_writer_fast_paths(dataset: LeRobotDataset) -> Iterator[None]:
    """While our frames are written, three of lerobot 0.6.1's per-episode costs that change nothing here
    are skipped (issue 17, the LP converter at LP's scale; the parquet is byte for byte the same,
    ``tests/test_writer.py``):

    * ``save_episode`` calls ``embed_images`` on every episode, a row-by-row
      ``datasets.map(embed_table_storage)`` (~8 ms a frame) that changes nothing when no column holds
      images (LP's raw files, a video build): it runs only for episodes with an image column;
    * ``datasets.Dataset.from_dict`` fingerprints each episode's table by hashing all of it:
      :func:`lerobot_lang.image_embedding.random_table_fingerprints`;
    * a pandas lookup of the task's index for every frame (13 %): a task's index, once it has one,
      comes from a dict (lerobot only appends tasks, so an index never changes).
    """
    embed_images = lerobot_dataset_writer.embed_images
    meta = dataset.meta

    def embed_images_if_any(episode):
        if any(require_storage_embed(feature) for feature in episode.features.values()):
            return embed_images(episode)
        return episode

    lerobot_dataset_writer.embed_images = embed_images_if_any
    meta.get_task_index = _remembered(meta.get_task_index)
    try:
        with random_table_fingerprints():
            yield
    finally:
        lerobot_dataset_writer.embed_images = embed_images
        del meta.get_task_index


def _remembered(lookup: Callable[[str], int | None]) -> Callable[[str], int | None]:
    """``lookup`` that remembers the indices it found (not a missing task's None)."""
    known: dict[str, int] = {}

    def get(task: str) -> int | None:
        if task not in known:
            index = lookup(task)
            if index is None:
                return None
            known[task] = index
        return known[task]

    return get


def _check_record(record: EpisodeRecord, features: dict, index: int) -> None:
    """Raise a ValueError naming the episode if ``record`` does not fit ``features``."""
    where = f"episode {index} ({record.task!r})"
    if not 0 < record.length <= MAX_EPISODE_FRAMES:
        raise ValueError(f"{where}: {record.length} frames; an episode needs 1..{MAX_EPISODE_FRAMES}")
    missing, extra = set(features) - set(record.frames), set(record.frames) - set(features)
    if missing or extra:
        raise ValueError(f"{where}: frame keys != features: missing {sorted(missing)}, extra {sorted(extra)}")
    for key, spec in features.items():
        array = record.frames[key]
        dtype = "uint8" if spec["dtype"] in ("video", "image") else spec["dtype"]
        if array.shape != (record.length, *spec["shape"]) or str(array.dtype) != dtype:
            raise ValueError(
                f"{where}: {key} is {array.dtype}{list(array.shape)}, expected {dtype}{[record.length, *spec['shape']]}"
            )
    starts = [s.start for s in record.subtasks]
    if starts != sorted(set(starts)) or any(not 0 <= s.start < s.end <= record.length for s in record.subtasks):
        raise ValueError(f"{where}: subtasks must start on distinct, increasing frames within 0..{record.length}")
    frames = [i.frame for i in record.interjections]
    if len(set(frames)) != len(frames) or any(not 0 <= f < record.length for f in frames):
        raise ValueError(f"{where}: interjections must be on distinct frames within 0..{record.length - 1}")


def _add_episode(dataset: LeRobotDataset, record: EpisodeRecord, uid: int) -> None:
    episode_uid = np.array([uid], dtype=np.int64)
    tasks = record.frame_tasks()
    # lerobot registers an episode's new tasks in set order (a new task_index per hash seed when an
    # interjection adds two): registered here first, in frame order, they get the same index every build
    dataset.meta.save_episode_tasks(list(dict.fromkeys(tasks)))
    for t, task in enumerate(tasks):
        frame = {key: array[t] for key, array in record.frames.items()}
        dataset.add_frame({**frame, sidecar.EPISODE_UID_FEATURE: episode_uid, "task": task})
    dataset.save_episode()


def _write_episode_files(root: Path, record: EpisodeRecord, index: int) -> None:
    """Write a :class:`RecordWithFiles`' files into the sidecar's ``episode_files/`` (never overwriting one)."""
    for name, data in getattr(record, "files", {}).items():
        try:
            path = sidecar.episode_file(root, name)
        except sidecar.SidecarError as error:
            raise ValueError(f"episode {index}: {error}") from None
        if path.exists():
            raise ValueError(f"episode {index}: two episodes have the episode file {name!r}")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)


def _episode_entry(record: EpisodeRecord, index: int) -> dict:
    """The JSON-able sidecar entry of one episode (also the input of its language rows), with its uid."""
    entry = {
        "episode_index": index,
        "length": record.length,
        "task": record.task,
        "spec": record.spec,
        "success": bool(record.success),
        "task_aug": list(record.task_aug),
        "subtasks": [asdict(s) for s in record.subtasks],
        "interjections": [asdict(i) for i in record.interjections],
        "info": record.info,
        "files": sorted(getattr(record, "files", {})),
    }
    entry = json.loads(json.dumps(entry, default=json_default))
    return {**entry, "uid": sidecar.episode_uid(entry, record.frames)}


def json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} in an episode's spec/info is not JSON-serialisable")


# ---------------------------------------------------------------- shards


def shard_ranges(num_episodes: int, workers: int) -> list[range]:
    bounds = np.linspace(0, num_episodes, workers + 1).round().astype(int)
    return [range(a, b) for a, b in itertools.pairwise(bounds) if b > a]


def merge_datasets(shard_roots: list[Path], dataset: Path, repo_id: str) -> None:
    """Merge datasets of the same features (a build's shards, DAgger's rounds) with lerobot's
    ``aggregate_datasets`` into a new ``dataset`` folder, then restore lerobot's frame schema. Our
    sidecar is not merged (:func:`lerobot_lang.repair.repair_sidecar` rebuilds it by uid).

    ``aggregate_datasets`` passes data through pandas and writes the 1-D vectors (``observation.state``,
    ``observation.objects``, ...) back as variable-size lists, where ``LeRobotDataset.create`` writes
    fixed-size lists; the merged data is cast back to the created schema, so the data parquet of a
    sharded build is byte-identical to the in-process build's. (With only 1-D numeric features the
    merge itself needs no workaround; the shards' former ArrayND rewrite for the 2-D
    ``observation.objects`` is gone.)
    """
    with _without_progress_bars(MERGE_BARS), skip_no_op_image_embedding():
        aggregate_datasets(
            repo_ids=[f"{repo_id}-{root.name}" for root in shard_roots],
            aggr_repo_id=repo_id,
            roots=shard_roots,
            aggr_root=dataset,
        )
    schema = get_hf_features_from_features(_info_features(dataset)).arrow_schema
    _rewrite_data_files(dataset, lambda table: table.cast(schema))


def merge_episode_files(shard_roots: list[Path], dataset: Path) -> None:
    """Link (or copy) each shard's episode files into the merged dataset (``aggregate_datasets`` skips
    them); the shards stay intact until the merged dataset is published."""
    for shard in shard_roots:
        source = sidecar.episode_files_dir(shard)
        for path in sorted(p for p in source.rglob("*") if p.is_file()) if source.is_dir() else []:
            target = sidecar.episode_files_dir(dataset) / path.relative_to(source)
            if target.exists():
                raise ValueError(f"two episodes have the episode file {path.relative_to(source).as_posix()!r}")
            target.parent.mkdir(parents=True, exist_ok=True)
            _link_or_copy(path, target)


def _link_or_copy(source: Path, target: Path) -> None:
    try:
        os.link(source, target)
    except OSError:
        shutil.copy2(source, target)


def _rewrite_data_files(root: Path, transform: Callable[[pa.Table], pa.Table]) -> None:
    for path in sorted((root / "data").rglob("*.parquet")):
        write_table_one_row_group_per_episode(transform(pq.read_table(path)), path)


# ---------------------------------------------------------------- language + sidecar


def finish_dataset(dataset: Path, entries: list[dict], workspace: Path, build: dict) -> None:
    """Write the sidecar files and lerobot's language columns into the finished frames."""
    sidecar.write_episode_entries(dataset, entries)
    sidecar.write_build(dataset, build)
    _write_language_columns(dataset, entries, workspace / "language_staging")


def _write_language_columns(dataset: Path, entries: list[dict], staging_dir: Path) -> None:
    """Stage, validate and write the language rows with lerobot's annotation writer."""
    episodes = list(iter_episodes(dataset))
    for episode, entry in zip(episodes, entries, strict=True):
        persistent, events = _language_rows(entry, episode.frame_timestamps)
        staging = EpisodeStaging(staging_dir, episode.episode_index)
        staging.write("plan", persistent)
        staging.write("interjections", events)
    video_keys = tuple(key for key in _info_features(dataset) if key.startswith(IMAGE_PREFIX))
    report = StagingValidator(dataset_camera_keys=video_keys).validate(episodes, staging_dir)
    if not report.ok:
        raise ValueError(f"language rows for {dataset} failed lerobot's validation: {report.errors[:5]}")
    LanguageColumnsWriter().write_all(episodes, staging_dir, dataset)
    with contextlib.redirect_stdout(io.StringIO()):  # it prints an "[annotate] ..." progress line
        Executor._ensure_annotation_metadata_in_info(dataset)


def _language_rows(entry: dict, frame_timestamps: Sequence[float]) -> tuple[list[dict], list[dict]]:
    """(persistent rows, event rows) of one episode; timestamps are the parquet's own frame times."""
    t0 = frame_timestamps[0]
    persistent = [_row("user", text, "task_aug", t0) for text in dict.fromkeys([entry["task"], *entry["task_aug"]])]
    persistent += [_row("assistant", s["text"], "subtask", frame_timestamps[s["start"]]) for s in entry["subtasks"]]
    plan_frames = sorted({0, *(i["frame"] for i in entry["interjections"])})
    persistent += [_row("assistant", _plan_text(entry, f), "plan", frame_timestamps[f]) for f in plan_frames]
    events = []
    for interjection in entry["interjections"]:
        t, text = frame_timestamps[interjection["frame"]], interjection["text"]
        events += [_row("user", text, "interjection", t), speech_atom(t, f"Okay: {text}")]
    return persistent, events


def _row(role: str, content: str, style: str, timestamp: float) -> dict:
    return {"role": role, "content": content, "style": style, "timestamp": float(timestamp), "camera": None,
            "tool_calls": None}


def _plan_text(entry: dict, frame: int) -> str:
    """A numbered list of the subtasks not finished at ``frame`` (the task if there are none)."""
    steps = [s["text"] for s in entry["subtasks"] if s["end"] > frame] or [entry["task"]]
    return "\n".join(f"{n}. {text}" for n, text in enumerate(steps, start=1))


def _info_features(dataset: Path) -> dict:
    return load_info(dataset).features


def build_record(options: WriteOptions, command: str, build_info: dict | None, entries: list[dict]) -> dict:
    return {
        "command": command,
        "format_version": sidecar.FORMAT_VERSION,
        "repo_id": options.repo_id,
        "fps": options.fps,
        "robot_type": options.robot_type,
        "total_episodes": len(entries),
        "total_frames": sum(entry["length"] for entry in entries),
        "versions": _versions(),
        **(build_info or {}),
    }


def _versions() -> dict:
    versions = {"python": platform.python_version()}
    for name in VERSIONED_PACKAGES:
        with contextlib.suppress(importlib.metadata.PackageNotFoundError):
            versions[name] = importlib.metadata.version(name)
    return versions
