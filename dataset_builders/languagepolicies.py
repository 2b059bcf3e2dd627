"""LanguagePolicies' raw demonstration JSON as a LeRobot dataset (``lerobot-lang build languagepolicies``).

Input (seed-systems-facts §1.6): a folder tree of sub-task files ``<scene>_1.json`` (pick) and
``<scene>_2.json`` (pour). Every sub-task file becomes one episode, in the order of their paths
relative to ``--src``; other ``.json`` files are skipped and counted.

Per episode:

* ``observation.state`` float32[7] = ``state/raw`` columns [0..5, 30] (six UR5 joints in rad and the
  gripper), one frame per recorded sim step; ``action`` = the next frame's state, as LP trains
  (``robot/trajectory/out``); the last frame's action is its own state (LP repeats the last row).
* ``observation.objects`` float32[30], LP's 6 detection rows ``[class_id, ymin, xmin, ymax, xmax]``
  flattened (names ``row0.class_id`` ... ``row5.xmax``), the same on every frame. Only the class ids
  are derivable from the scene (``ints``: bowl id = class id, cup id + 20, as LP's one-hot); the
  boxes are 0 because LP's camera calibration is only in the GDrive scene file. Rows follow ``ints`` (bowls, then cups); unused rows are all 0.
* ``task`` = ``voice`` (LP's own sentence, verbatim). One ``subtask`` row (the sentence, from frame 0)
  and a spec (:class:`~lerobot_lang.language.sentences.TaskSpec`: action pick | pour, the target's
  index in the spec's ``scene`` (object dicts, as the sim's), amount "little" if ``amount`` < 150
  else "all", as LP's ``voice.py``). The
  pick/pour pairing is in ``info``: ``scene_id``, ``phase`` and ``pair`` (the partner file, or None
  if it is missing, counted as unpaired).
* The one image LP captured at sub-task start (320x569 BGR) is NOT a per-frame video: it is stored
  once, as an RGB PNG (lossless), with the planned ``trajectory`` (for LP's MAE metric) and the full
  32-d ``state/raw`` as ``.npy`` files, among the sidecar's episode files (``<file path without
  .json>/{image.png,trajectory.npy,state_raw.npy}``, :func:`lerobot_lang.sidecar.episode_file`); ``info["files"]`` gives the dataset-relative
  paths. The scene's object table (``ints``/``floats``: LP id, class id, kind, colour, size, shape,
  x, y, yaw in the robot frame) is in ``info["objects"]``.
* ``voice`` is parsed with our parser (:func:`~lerobot_lang.language.parser.parse_command`); a
  sentence it cannot read, or that names another action, target or amount than the file records,
  is a warning (kept in ``info["warnings"]``, counted in the summary), not an error; ``lerobot-lang
  check`` then reports it as a warning too.

``fps`` is not in LP's code (the CoppeliaSim step time is in the GDrive scene only); ``--fps``
defaults to 20, the control rate DESIGN.md states for LP's scene and our sim.

Safety: JSON is parsed as data, ``.npy`` is read with ``allow_pickle=False`` and nothing else is
loaded. A pickle file (``*.pkl``, e.g. LP's ``normalization_v2.pkl``) in ``--src`` stops the build
unless ``--allow-pickle`` is given, because unpickling runs code; with it, ``normalization_v2.pkl``
(min/max of the 7 training columns) is read into the build record and other pickles are skipped.
Symlinks that resolve outside ``--src`` are refused; symlinked folders are not followed.

Bad input (malformed JSON, a missing or ill-shaped field, NaN, an empty or non-ASCII sentence, a
wrong image size, ...) stops the build with one line naming the file and field; nothing is written.
"""

from __future__ import annotations

import functools
import io
import json
import math
import os
import pickle
import re
import shlex
import time
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import orjson

from dataset_builders import FLOAT32_MAX, first_row_beyond_float32
from dataset_builders.scaleout import IN_PROCESS, ScaleOut, SlurmSubmission, scale_argv
from lerobot_lang import sidecar
from lerobot_lang.errors import InputError
from lerobot_lang.language.catalog import (
    CATALOG_VERSION,
    ObjectSpec,
    object_from_class_id,
)
from lerobot_lang.language.sentences import TaskSpec
from lerobot_lang.policies.common.constants import (
    N_DETECTIONS,
    OBJECTS_SHAPE,
    OBS_OBJECTS,
    object_feature_names,
)

DEFAULT_FPS = 20
STATE_COLUMNS = [0, 1, 2, 3, 4, 5, 30]  # six joint positions + gripper position (facts §1.6)
RAW_STATE_WIDTH = 32
IMAGE_SHAPE = (320, 569, 3)
MAX_OBJECTS = N_DETECTIONS  # LP's detector slots
PHASES = {"1": "pick", "2": "pour"}
PHASE_TARGET_TYPE = {"pick": "cup", "pour": "bowl"}
LITTLE_BELOW_DEGREES = 150  # voice.py: amount < 150 -> "little"
CUP_CLASS_OFFSET = 20
LP_IDS = {"bowl": range(1, 21), "cup": range(1, 4)}  # utils/voice.py: map_bowls 1..20, map_cups 1..3
NORMALIZATION_FILE = "normalization_v2.pkl"
PICKLE_SUFFIXES = (".pkl", ".pickle")
FEATURES = {
    "observation.state": {"dtype": "float32", "shape": (7,), "names": ["j1", "j2", "j3", "j4", "j5", "j6", "gripper"]},
    "action": {"dtype": "float32", "shape": (7,), "names": ["j1", "j2", "j3", "j4", "j5", "j6", "gripper"]},
    OBS_OBJECTS: {"dtype": "float32", "shape": OBJECTS_SHAPE, "names": object_feature_names(MAX_OBJECTS)},
}


class SourceError(InputError):
    """A source file is unusable: the message names the file and the field."""


@dataclass(frozen=True)
class SubtaskFile:
    """One ``<scene>_<1|2>.json`` file found under ``--src``."""

    path: Path
    relative: str  # POSIX path relative to --src
    scene_id: str
    phase: str  # "pick" | "pour"
    pair: str | None  # the partner file's relative path


@dataclass(frozen=True)
class SourceScan:
    """What :func:`scan_source` found."""

    files: tuple[SubtaskFile, ...]
    skipped_json: tuple[str, ...]
    pickles: tuple[str, ...]
    normalization: Path | None


@dataclass(frozen=True)
class LPBuildReport:
    """What a LanguagePolicies build produced."""

    out: Path
    episodes: int
    frames: int
    unpaired: int
    skipped_json: int
    skipped_pickles: int
    warnings: tuple[str, ...]
    seconds: float

    def summary(self) -> str:
        return (
            f"wrote {self.episodes} LanguagePolicies episodes ({self.frames} frames) to {self.out} in "
            f"{self.seconds:.1f}s; {self.unpaired} without their pick/pour partner; skipped "
            f"{self.skipped_json} other .json and {self.skipped_pickles} pickle files; "
            f"{len(self.warnings)} sentence warnings"
        )


# ---------------------------------------------------------------- build


def build_languagepolicies(
    src: Path,
    out: Path,
    *,
    fps: int = DEFAULT_FPS,
    scale: ScaleOut = IN_PROCESS,
    overwrite: bool = False,
    allow_pickle: bool = False,
    repo_id: str | None = None,
) -> LPBuildReport:
    """Convert every LP sub-task file under ``src`` into one LeRobot dataset at ``out``.

    ``scale`` splits the files into shards (:class:`dataset_builders.scaleout.ScaleOut`). Raises
    :class:`SourceError` (bad source) or :class:`FileExistsError` (``out``); nothing is then written.
    Returns the report, or a :class:`dataset_builders.scaleout.SlurmSubmission` for a slurm build.
    """
    if not _is_int(fps) or fps < 1:
        raise SourceError(f"fps must be an integer >= 1, got fps={fps!r}")
    scan = scan_source(src)
    if scan.pickles and not allow_pickle:
        raise SourceError(
            f"{scan.pickles[0]}: pickle files can run code when loaded; pass --allow-pickle to read "
            f"{NORMALIZATION_FILE} (other pickles are then skipped)"
        )
    normalization = read_normalization(scan.normalization) if scan.normalization and allow_pickle else None
    from dataset_builders.shards import write_sharded  # imports lerobot
    from lerobot_lang.publish import check_output_dir
    from lerobot_lang.sidecar import read_episode_entries

    out = check_output_dir(out, overwrite)
    started = time.monotonic()
    written = write_sharded(
        functools.partial(subtask_records, files=scan.files),
        len(scan.files),
        out,
        scale=scale,
        repo_id=repo_id or f"local/{out.name}",
        fps=fps,
        build_command=shlex.join(lp_command(src, out, fps, scale, allow_pickle)),
        features=FEATURES,
        robot_type="ur5_languagepolicies",
        overwrite=overwrite,
        fork_workers=True,  # the workers parse files: forked, they skip re-importing lerobot
        build_info={"builder": "languagepolicies", "catalog_version": CATALOG_VERSION, "src": str(Path(src).resolve()), "normalization": normalization},
    )
    if isinstance(written, SlurmSubmission):
        return written
    entries = read_episode_entries(out)
    return LPBuildReport(
        out=out,
        episodes=len(entries),
        frames=sum(entry["length"] for entry in entries),
        unpaired=sum(entry["info"]["pair"] is None for entry in entries),
        skipped_json=len(scan.skipped_json),
        skipped_pickles=len(scan.pickles) - (scan.normalization is not None),
        warnings=tuple(w for entry in entries for w in entry["info"]["warnings"]),
        seconds=time.monotonic() - started,
    )


def lp_command(src: Path, out: Path, fps: int, scale: ScaleOut, allow_pickle: bool) -> list[str]:
    argv = ["lerobot-lang", "build", "languagepolicies", "--src", str(src), "--out", str(out)]
    argv += ["--fps", str(fps), *scale_argv(scale)] + (["--allow-pickle"] if allow_pickle else [])
    return argv


def subtask_records(indices: Sequence[int], *, files: Sequence[SubtaskFile]) -> Iterator:
    """The episode records of ``files[i]`` for ``i`` in ``indices`` (runs in shard workers)."""
    for index in indices:
        yield subtask_record(files[index])


# ---------------------------------------------------------------- source tree


def scan_source(src: Path) -> SourceScan:
    """Find the sub-task files (with their pick/pour partners) and pickles under ``src``."""
    root = Path(src).expanduser()
    if not root.is_dir():
        raise SourceError(f"--src {src}: not a directory")
    root = root.resolve()
    found: dict[str, tuple[Path, str, str]] = {}
    skipped, pickles = [], []
    for path in walk_inside(root):
        relative = path.relative_to(root).as_posix()
        if path.suffix.lower() in PICKLE_SUFFIXES:
            pickles.append(relative)
        elif path.suffix.lower() == ".json":
            stem, _, number = path.stem.rpartition("_")
            if stem and number in PHASES:
                found[relative] = (path, stem, PHASES[number])
            else:
                skipped.append(relative)
    if not found:
        raise SourceError(f"--src {root}: no LanguagePolicies sub-task files (<scene>_1.json / <scene>_2.json)")
    files = []
    for relative, (path, scene_id, phase) in sorted(found.items()):
        partner = relative[: -len("1.json")] + ("2.json" if phase == "pick" else "1.json")
        files.append(SubtaskFile(path, relative, scene_id, phase, partner if partner in found else None))
    normalization = next((root / p for p in pickles if Path(p).name == NORMALIZATION_FILE), None)
    return SourceScan(tuple(files), tuple(skipped), tuple(pickles), normalization)


def walk_inside(root: Path) -> Iterator[Path]:
    """Every file under ``root``, sorted; a symlink resolving outside ``root`` raises, linked folders are not entered."""
    for folder, dirs, names in os.walk(root):
        dirs.sort()
        for name in sorted(dirs) + sorted(names):
            path = Path(folder) / name
            if path.is_symlink() and not path.resolve().is_relative_to(root):
                raise SourceError(f"{path}: symlink points outside --src {root} (to {path.resolve()})")
        yield from (Path(folder) / name for name in sorted(names) if (Path(folder) / name).is_file())


def read_normalization(path: Path) -> dict:
    """LP's ``normalization_v2.pkl`` (``values[0]`` = min, ``values[1]`` = max): only with --allow-pickle."""
    try:
        with path.open("rb") as f:
            values = np.asarray(pickle.load(f), dtype=np.float64)  # unpickling: the user allowed it (--allow-pickle)
    except Exception as error:  # a pickle can raise anything
        raise SourceError(f"{path}: cannot read the normalisation pickle: {error}") from error
    if values.ndim != 2 or values.shape[0] != 2 or not np.isfinite(values).all():
        raise SourceError(f"{path}: expected [min row, max row] of finite numbers, got shape {list(values.shape)}")
    return {"min": values[0].tolist(), "max": values[1].tolist()}


# ---------------------------------------------------------------- one sub-task file


def subtask_record(source: SubtaskFile):
    """Read, check and convert one sub-task file (raises :class:`SourceError` naming file and field)."""
    from dataset_builders.writer import RecordWithFiles
    from lerobot_lang.envs.episode import Subtask

    data = load_json(source.path)
    voice = check_sentence(data, source)
    raw = number_array(data, "state/raw", source, width=RAW_STATE_WIDTH, min_rows=1)
    trajectory = number_array(data, "trajectory", source, width=7, min_rows=1)
    image = check_image(data, source)
    scene = scene_objects(data, source)
    spec, target = task_spec(data, scene, source)
    if field(data, "name", str, source) != source.scene_id:
        raise SourceError(f"{source.path}: field 'name' is {data['name']!r}, the file name says {source.scene_id!r}")
    state = raw[:, STATE_COLUMNS].astype(np.float32)
    length = len(state)
    folder = source.relative[: -len(".json")]
    files = {
        f"{folder}/image.png": png_bytes(image),
        f"{folder}/trajectory.npy": npy_bytes(trajectory),
        f"{folder}/state_raw.npy": npy_bytes(raw.astype(np.float32)),
    }
    return RecordWithFiles(
        frames={
            "observation.state": state,
            "action": np.concatenate([state[1:], state[-1:]]),  # next state; the last frame holds
            OBS_OBJECTS: np.repeat(detection_rows(scene).reshape(1, -1), length, axis=0),  # (length, 30)
        },
        task=voice,
        spec={**spec.to_dict(), "scene": [obj.to_dict() for obj in scene]},  # as the sim's specs
        subtasks=[Subtask(0, length, voice)],
        info={
            "source": source.relative,
            "scene_id": source.scene_id,
            "phase": source.phase,
            "pair": source.pair,
            "lp_target": target,
            "amount_degrees": data["amount"],
            "objects": object_table(data, scene),
            "image_shape": list(IMAGE_SHAPE),
            "files": {Path(name).stem: sidecar.episode_file(Path(), name).as_posix() for name in files},  # from root
            "last_action": "the last frame's action is its own state",
            "warnings": sentence_warnings(voice, scene, spec, source),
        },
        files=files,
    )


def load_json(path: Path) -> dict:
    """Parse ``path`` as a JSON object; NaN/Infinity literals are refused.

    orjson parses a valid file (strict JSON: it accepts a subset of what ``json`` does, with the same
    values; 1.7x faster on LP's 3 MB files); anything it refuses is parsed again by ``json``, which
    accepts what orjson cannot (integers beyond 64 bits, lone surrogates) and words the errors."""
    try:
        text = path.read_bytes()
    except OSError as error:
        raise SourceError(f"{path}: cannot read: {error.strerror}") from error
    data = _with_image_read_by_numpy(text)
    if data is None:
        try:
            data = orjson.loads(text)
        except orjson.JSONDecodeError:
            data = _load_json_slowly(path, text)
    if not isinstance(data, dict):
        raise SourceError(f"{path}: expected a JSON object, got {type(data).__name__}")
    return data


_IMAGE_VALUE = re.compile(rb'"image"\s*:\s*(?=\[)')
_IMAGE_SKELETON = b"[" + b",".join(
    [b"[" + b",".join([b"[" + b"," * (IMAGE_SHAPE[2] - 1) + b"]"] * IMAGE_SHAPE[1]) + b"]"] * IMAGE_SHAPE[0]) + b"]"
"""The brackets and commas of a 320 x 569 x 3 nested list, with the numbers and whitespace left out."""


def _with_image_read_by_numpy(text: bytes) -> dict | None:
    """The file's object, its ``image`` already a uint8-valued int64 array, or None to parse it the ordinary way.

    The image is 546,240 of a file's integers: orjson makes a Python int of each (~80 ms a file) and
    ``np.asarray`` walks them again (~100 ms), most of the converter's time (issue 17). Here the image's
    text is cut out and read by numpy (~20 ms) and orjson parses the rest. Only an image that is exactly
    what LP writes takes this path: the shape's brackets, plain decimal integers 0..255 without leading
    zeros, one top-level ``image`` key; anything else (floats, signs, another shape, a nested or
    repeated key, invalid JSON) returns None, and the ordinary parse reads, or words the error about, it."""
    match = _IMAGE_VALUE.search(text)
    if match is None:
        return None
    start, end = match.end(), text.find(b"]]]", match.end()) + 3
    span = text[start:end]
    if end < 3 or span.translate(None, b"0123456789 \t\r\n") != _IMAGE_SKELETON:
        return None
    with warnings.catch_warnings():  # numpy warns where the text stops parsing; the count below catches it
        warnings.simplefilter("ignore", DeprecationWarning)
        values = np.fromstring(span.translate(None, b"[]"), dtype=np.int64, sep=",")
    if values.size != math.prod(IMAGE_SHAPE) or values.min() < 0 or values.max() > 255:
        return None
    canonical_digits = values.size + np.count_nonzero(values >= 10) + np.count_nonzero(values >= 100)
    if len(span.translate(None, b"[], \t\r\n")) != canonical_digits:  # a leading zero, or an overflow
        return None
    try:
        data = orjson.loads(text[:start] + b"null" + text[end:])
    except orjson.JSONDecodeError:
        return None
    if not isinstance(data, dict) or "image" not in data or data["image"] is not None:
        return None
    data["image"] = values.reshape(IMAGE_SHAPE)
    return data


def _load_json_slowly(path: Path, text: bytes):
    try:
        return json.loads(text, parse_constant=_refuse_constant)
    except UnicodeDecodeError as error:
        raise SourceError(f"{path}: not UTF-8 text ({error.reason} at byte {error.start})") from error
    except json.JSONDecodeError as error:
        raise SourceError(f"{path}: invalid JSON (line {error.lineno}, column {error.colno}: {error.msg})") from error
    except RecursionError as error:
        raise SourceError(f"{path}: invalid JSON (nested too deeply)") from error
    except _NonFinite as error:
        raise SourceError(f"{path}: invalid JSON number {error} (NaN/Infinity are not allowed)") from error


class _NonFinite(Exception):
    pass


def _refuse_constant(name: str):
    raise _NonFinite(name)


def field(data: dict, key: str, kinds, source: SubtaskFile):
    """``data[key]`` if present and of ``kinds`` (bool is never a number)."""
    if key not in data:
        raise SourceError(f"{source.path}: missing field {key!r}")
    value = data[key]
    if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in _as_tuple(kinds)):
        raise SourceError(f"{source.path}: field {key!r} is {type(value).__name__}, expected {_kind_names(kinds)}")
    return value


def number_array(data: dict, key: str, source: SubtaskFile, *, width: int, min_rows: int) -> np.ndarray:
    """``data[key]`` as a finite float64 [rows, width] array."""
    value = field(data, key, list, source)
    array = _numeric_array(value, key, source)
    if array.ndim != 2 or array.shape[1] != width or array.shape[0] < min_rows:
        raise SourceError(f"{source.path}: field {key!r} has shape {list(array.shape)}, expected [T >= {min_rows}, {width}]")
    if not np.isfinite(array).all():
        row = int(np.argwhere(~np.isfinite(array))[0][0])
        raise SourceError(f"{source.path}: field {key!r} has a non-finite value in row {row}")
    if (row := first_row_beyond_float32(array)) is not None:
        raise SourceError(f"{source.path}: field {key!r} has a value in row {row} beyond float32's range "
                          f"(|x| > {FLOAT32_MAX:.3g}; the dataset stores float32)")
    return array


def _numeric_array(value, key: str, source: SubtaskFile) -> np.ndarray:
    try:
        array = np.asarray(value)
    except ValueError as error:  # ragged nesting
        raise SourceError(f"{source.path}: field {key!r} is not a rectangular array ({error})") from error
    if array.dtype.kind not in "iuf" or array.dtype == np.bool_:
        raise SourceError(f"{source.path}: field {key!r} must hold only numbers (found {array.dtype.kind!r} values)")
    return array.astype(np.float64, copy=False)


def check_sentence(data: dict, source: SubtaskFile) -> str:
    voice = field(data, "voice", str, source)
    if not voice.strip():
        raise SourceError(f"{source.path}: field 'voice' is an empty sentence")
    if not voice.isascii():
        bad = next(c for c in voice if not c.isascii())
        raise SourceError(f"{source.path}: field 'voice' has a non-ASCII character {bad!r} (LP sentences are ASCII)")
    return voice


def check_image(data: dict, source: SubtaskFile) -> np.ndarray:
    """LP's BGR image as an RGB uint8 array of ``IMAGE_SHAPE``."""
    value = data.get("image")
    array = value if isinstance(value, np.ndarray) else _numeric_array(field(data, "image", list, source), "image", source)
    if array.shape != IMAGE_SHAPE:
        raise SourceError(f"{source.path}: field 'image' has shape {list(array.shape)}, expected {list(IMAGE_SHAPE)}")
    whole = array.dtype.kind in "iu" or (np.isfinite(array).all() and (array == np.round(array)).all())
    if not whole or array.min() < 0 or array.max() > 255:
        raise SourceError(f"{source.path}: field 'image' must hold integers 0..255")
    return np.ascontiguousarray(array.astype(np.uint8)[..., ::-1])


def scene_objects(data: dict, source: SubtaskFile) -> list[ObjectSpec]:
    """The scene from ``ints`` = [n_bowls, n_cups, bowl ids..., cup ids...] (bowl id = class id, cup id + 20)."""
    ints = field(data, "ints", list, source)
    if len(ints) < 2 or not all(_is_int(n) for n in ints):
        raise SourceError(f"{source.path}: field 'ints' must be integers [n_bowls, n_cups, ids...], got {ints!r}"[:300])
    n_bowls, n_cups = ints[:2]
    if n_bowls < 0 or n_cups < 0 or n_bowls + n_cups > MAX_OBJECTS or len(ints) != 2 + n_bowls + n_cups:
        raise SourceError(
            f"{source.path}: field 'ints' {ints!r} must be [n_bowls, n_cups] + that many ids, <= {MAX_OBJECTS} objects"
        )
    class_ids = ints[2 : 2 + n_bowls] + [cup + CUP_CLASS_OFFSET for cup in ints[2 + n_bowls :]]
    scene = []
    for class_id, kind in zip(class_ids, ["bowl"] * n_bowls + ["cup"] * n_cups, strict=True):
        try:
            obj = object_from_class_id(class_id)
        except ValueError:
            obj = None
        if obj is None or obj.kind != kind:
            lp_id = class_id - (CUP_CLASS_OFFSET if kind == "cup" else 0)
            raise SourceError(f"{source.path}: field 'ints' has an unknown {kind} id {lp_id}")
        scene.append(obj)
    floats = _numeric_array(field(data, "floats", list, source), "floats", source)
    if floats.shape != (3 * len(scene),) or not np.isfinite(floats).all() or first_row_beyond_float32(floats) is not None:
        raise SourceError(f"{source.path}: field 'floats' must be {3 * len(scene)} finite numbers ([x, y, yaw] per "
                          f"object in 'ints', within float32's range), got shape {list(floats.shape)}")  # fmt: skip
    return scene


def task_spec(data: dict, scene: list[ObjectSpec], source: SubtaskFile) -> tuple[TaskSpec, dict]:
    """The spec from ``target/id``, ``target/type``, ``amount`` and ``phase`` (checked against the file name)."""
    phase = field(data, "phase", int, source)
    if phase != list(PHASES.values()).index(source.phase):
        raise SourceError(f"{source.path}: field 'phase' is {phase!r}, the file name says {source.phase} ({source.phase == 'pour':d})")
    target_type = field(data, "target/type", str, source)
    if target_type != PHASE_TARGET_TYPE[source.phase]:
        raise SourceError(f"{source.path}: field 'target/type' is {target_type!r}; a {source.phase} targets a "
                          f"{PHASE_TARGET_TYPE[source.phase]}")  # fmt: skip
    target_id = field(data, "target/id", int, source)
    if target_id not in LP_IDS[target_type]:  # a cup id -1 would otherwise name bowl class 19
        ids = LP_IDS[target_type]
        raise SourceError(f"{source.path}: field 'target/id' is {target_id}; LP's {target_type} ids are {ids[0]}..{ids[-1]}")
    class_id = target_id + (CUP_CLASS_OFFSET if target_type == "cup" else 0)
    matches = [i for i, obj in enumerate(scene) if obj.class_id == class_id]
    if len(matches) != 1:
        raise SourceError(f"{source.path}: field 'target/id' {target_id} names {len(matches)} {target_type}s in 'ints'")
    amount = field(data, "amount", (int, float), source)
    if not math.isfinite(amount) or not 0 < amount <= 360:
        raise SourceError(f"{source.path}: field 'amount' must be a pour angle in degrees, 0 < amount <= 360, got {amount!r}")
    spec = TaskSpec(
        action=source.phase,
        target_index=matches[0],
        amount=("little" if amount < LITTLE_BELOW_DEGREES else "all") if source.phase == "pour" else None,
        target=scene[matches[0]].to_dict(),
    )
    return spec, {"id": target_id, "type": target_type}


def object_table(data: dict, scene: list[ObjectSpec]) -> list[dict]:
    """One row per scene object: LP id, class id, attributes and [x, y, yaw] from ``floats`` (checked)."""
    poses = np.asarray(data["floats"], dtype=np.float64).reshape(len(scene), 3)
    return [
        {
            "lp_id": obj.class_id - (CUP_CLASS_OFFSET if obj.kind == "cup" else 0),
            "class_id": obj.class_id,
            **obj.to_dict(),
            "x": float(x),
            "y": float(y),
            "yaw": float(yaw),
        }
        for obj, (x, y, yaw) in zip(scene, poses, strict=True)
    ]


def detection_rows(scene: list[ObjectSpec]) -> np.ndarray:
    """LP's [6, 5] detection rows: the class ids of the scene, boxes unknown (0)."""
    rows = np.zeros((MAX_OBJECTS, 5), dtype=np.float32)
    rows[: len(scene), 0] = [obj.class_id for obj in scene]
    return rows


def sentence_warnings(voice: str, scene: list[ObjectSpec], spec: TaskSpec, source: SubtaskFile) -> list[str]:
    """Empty if our parser reads ``voice`` as the file's action, target and amount; else one warning."""
    from lerobot_lang.language.parser import parse_command

    try:
        parsed = parse_command(voice, scene)
    except ValueError as error:
        return [f"{source.relative}: field 'voice' {voice!r}: our parser cannot read it ({error})"]
    got = (parsed.action, parsed.target_index, parsed.amount)
    expected = (spec.action, spec.target_index, spec.amount)
    if got == expected:
        return []
    return [(f"{source.relative}: field 'voice' {voice!r} parses as (action, target index, amount) {got}, "
             f"the file records {expected}")]


def png_bytes(image_rgb: np.ndarray) -> bytes:
    import cv2

    ok, encoded = cv2.imencode(".png", image_rgb[..., ::-1])
    if not ok:
        raise RuntimeError("opencv could not encode a PNG")
    return encoded.tobytes()


def npy_bytes(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, array, allow_pickle=False)
    return buffer.getvalue()


def _is_int(value) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def _as_tuple(kinds) -> tuple:
    return kinds if isinstance(kinds, tuple) else (kinds,)


def _kind_names(kinds) -> str:
    names = {int: "an integer", float: "a number", str: "a string", list: "a list", dict: "an object"}
    return " or ".join(names.get(k, k.__name__) for k in _as_tuple(kinds))
