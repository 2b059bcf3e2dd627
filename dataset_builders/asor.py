"""ASOR / Pay-Attention robot demonstrations as a LeRobot dataset (``lerobot-lang build asor``).

Input (seed-systems-facts §3.5, §4.1), the layout ASOR's ``DatasetController_hybrid.py`` reads::

    <src>/<task>_task_annotation.csv          rows: sentence, demo id, demo id, ...  (task 5001 pick-up, 5002 push)
    <src>/<task>/<dem>-joints.npy             float rows [timestamp, task, user, 7 commands]
    <src>/<task>/<dem>/robot/camera-N/<timestamp>.jpg

Every demo named in an annotation file becomes one episode (tasks in numeric order, then demos in
their order in the file). Demo folders that no annotation names are skipped and counted; the
``human/`` folders (the human's demonstration video) are not converted.

Per episode:

* ``observation.state`` float32[7] = the 7 commands reordered to our ``[j1..j6, gripper]``: the npy
  keeps the recorder's column order after ``time, task, user`` with ``robot, reward, human``
  dropped, i.e. ``[gripper, joint1..joint6]`` (facts §3.5). ``action`` = the next kept row's
  commands; the last frame's action is its own state.
* ``observation.images.camera_N`` from ``robot/camera-N`` (all demos must have the same cameras and
  one image size, optionally ``--resize``\\ d).
* Images are matched to joint rows by timestamp: for each row and camera the image with the nearest
  timestamp, if it is within ``--tolerance`` (default: half the median spacing of the demo's joint
  timestamps, so one image cannot serve two rows). Joint rows without a matched image in every
  camera are dropped; images no kept row uses are ignored. Both counts are in ``info`` and the
  summary line.
* ``task`` = the annotation sentence (e.g. "pick-up white towel"); the spec is a
  :class:`~lerobot_lang.language.sentences.TaskSpec` (action pick | push, ``target`` = the ASOR object
  and its colour); ASOR's ids (task, user, object 1..8 and descriptor 1..5 as in ASOR's code) are in
  ``info``.

``fps`` is not in the ASOR code; ``--fps`` defaults to 10 (state it for your recording).
Only ``.npy`` (``allow_pickle=False``), CSV and JPEG files are read. Paths are resolved and must stay
inside ``--src`` (a symlink out of it is refused). Bad input stops the build with one line naming the
file and field; nothing is written.
"""

from __future__ import annotations

import csv
import functools
import re
import shlex
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dataset_builders import FLOAT32_MAX, first_row_beyond_float32
from dataset_builders.languagepolicies import SourceError
from dataset_builders.scaleout import IN_PROCESS, ScaleOut, SlurmSubmission, scale_argv
from lerobot_lang.language.sentences import TaskSpec

DEFAULT_FPS = 10
JOINT_COLUMNS = 10  # timestamp, task, user, 7 commands (ASOR's csv_col_num)
STATE_ORDER = [4, 5, 6, 7, 8, 9, 3]  # npy columns of [joint1..joint6, gripper]
TASK_ACTIONS = {5001: "pick", 5002: "push"}
VERBS = {"pick-up": "pick", "push": "push"}
OBJECTS = {"plate": 1, "box": 2, "qr-box": 3, "bubble-wrap": 4, "bowl": 5, "towel": 6, "dumble": 7, "ring": 8}
DESCRIPTORS = {"white": 1, "blue": 2, "black-white": 3, "black": 4, "red": 5}
ANNOTATION = re.compile(r"^(\d+)_task_annotation\.csv$")
CAMERA = re.compile(r"^camera-(\d+)$")


@dataclass(frozen=True)
class Demo:
    """One annotated demonstration."""

    task: int
    dem: str
    sentence: str
    annotation: str  # the csv's path relative to --src


@dataclass(frozen=True)
class AsorBuildReport:
    out: Path
    episodes: int
    frames: int
    cameras: tuple[str, ...]
    dropped_rows: int
    unused_images: int
    unannotated_demos: int
    seconds: float

    def summary(self) -> str:
        return (
            f"wrote {self.episodes} ASOR episodes ({self.frames} frames, cameras {', '.join(self.cameras)}) to "
            f"{self.out} in {self.seconds:.1f}s; dropped {self.dropped_rows} joint rows without an image in every "
            f"camera, ignored {self.unused_images} unmatched images, skipped {self.unannotated_demos} unannotated demos"
        )


def build_asor(
    src: Path,
    out: Path,
    *,
    fps: int = DEFAULT_FPS,
    tolerance: float | None = None,
    resize: tuple[int, int] | None = None,
    overwrite: bool = False,
    repo_id: str | None = None,
    scale: ScaleOut = IN_PROCESS,
) -> AsorBuildReport | SlurmSubmission:
    """Convert the annotated ASOR demos under ``src`` into one LeRobot dataset at ``out``.

    ``scale`` splits the demos into shards (:class:`dataset_builders.scaleout.ScaleOut`); a slurm build
    returns its :class:`dataset_builders.scaleout.SlurmSubmission`.
    """
    if not isinstance(fps, int) or fps < 1 or (tolerance is not None and not tolerance >= 0):
        raise SourceError(f"fps must be an integer >= 1 and tolerance >= 0, got fps={fps!r}, tolerance={tolerance!r}")
    root = _source_root(src)
    demos, unannotated = find_demos(root)
    cameras = demo_cameras(root, demos[0])
    from dataset_builders.shards import write_sharded  # imports lerobot
    from lerobot_lang.publish import check_output_dir
    from lerobot_lang.sidecar import read_episode_entries

    out = check_output_dir(out, overwrite)
    started = time.monotonic()
    make_records = functools.partial(demo_records, root=root, demos=tuple(demos), cameras=tuple(cameras),
                                     tolerance=tolerance, resize=resize)
    argv = ["lerobot-lang", "build", "asor", "--src", str(src), "--out", str(out), "--fps", str(fps), *scale_argv(scale)]
    argv += ["--tolerance", str(tolerance)] if tolerance is not None else []
    argv += ["--resize", "{}x{}".format(*resize)] if resize else []
    written = write_sharded(
        make_records,
        len(demos),
        out,
        scale=scale,
        repo_id=repo_id or f"local/{out.name}",
        fps=fps,
        build_command=shlex.join(argv),
        robot_type="al5d_asor",
        overwrite=overwrite,
        fork_workers=True,  # the workers parse files: forked, they skip re-importing lerobot
        build_info={"builder": "asor", "src": str(root), "cameras": list(cameras), "unannotated_demos": unannotated},
    )
    if isinstance(written, SlurmSubmission):
        return written
    entries = read_episode_entries(out)
    return AsorBuildReport(
        out=out,
        episodes=len(entries),
        frames=sum(e["length"] for e in entries),
        cameras=tuple(f"camera_{n}" for n in cameras),
        dropped_rows=sum(e["info"]["dropped_rows"] for e in entries),
        unused_images=sum(e["info"]["unused_images"] for e in entries),
        unannotated_demos=len(unannotated),
        seconds=time.monotonic() - started,
    )


def _source_root(src: Path) -> Path:
    root = Path(src).expanduser()
    if not root.is_dir():
        raise SourceError(f"--src {src}: not a directory")
    return root.resolve()


def inside(root: Path, path: Path) -> Path:
    """``path`` resolved; raises if it (e.g. through a symlink) leaves ``root``."""
    resolved = path.resolve()
    if not resolved.is_relative_to(root):
        raise SourceError(f"{path}: points outside --src {root} (to {resolved})")
    return resolved


# ---------------------------------------------------------------- annotations and demos


def find_demos(root: Path) -> tuple[list[Demo], list[str]]:
    """The annotated demos (checked to exist) and the demo folders no annotation names."""
    demos = []
    tables = sorted((int(m.group(1)), p) for p in root.iterdir() if (m := ANNOTATION.match(p.name)))
    if not tables:
        raise SourceError(f"--src {root}: no <task>_task_annotation.csv file")
    for task, path in tables:
        demos += read_annotation(root, inside(root, path), task)
    seen = {}
    for demo in demos:
        key = (demo.task, demo.dem)
        if key in seen:
            raise SourceError(f"{root / demo.annotation}: demo {demo.dem} is annotated twice ({seen[key]!r}, {demo.sentence!r})")
        seen[key] = demo.sentence
    annotated = {(d.task, d.dem) for d in demos}
    unannotated = sorted(
        f"{task}/{p.name}"
        for task, _ in tables
        if (root / str(task)).is_dir()
        for p in (root / str(task)).iterdir()
        if p.is_dir() and (task, p.name) not in annotated
    )
    return demos, unannotated


def read_annotation(root: Path, path: Path, task: int) -> list[Demo]:
    """ASOR's annotation rows: ``sentence,dem,dem,...`` (csv with quotechar ``|``, as its reader)."""
    if task not in TASK_ACTIONS:
        raise SourceError(f"{path}: unknown ASOR task {task}; known: {sorted(TASK_ACTIONS)}")
    try:
        with path.open(encoding="utf-8", newline="") as f:
            rows = list(csv.reader(f, delimiter=",", quotechar="|"))
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise SourceError(f"{path}: cannot read the annotation csv ({error})") from error
    relative = path.relative_to(root).as_posix()
    demos = []
    for number, row in enumerate(rows, start=1):
        if not any(cell.strip() for cell in row):
            continue
        sentence, dems = row[0].strip(), [d.strip() for d in row[1:] if d.strip()]
        parse_sentence(sentence, task, f"{path}: row {number}")
        if not dems:
            raise SourceError(f"{path}: row {number} ({sentence!r}) names no demo ids")
        for dem in dems:
            if not re.fullmatch(r"[A-Za-z0-9_-]+", dem):
                raise SourceError(f"{path}: row {number}: demo id {dem!r} is not a folder name")
            demos.append(Demo(task, dem, sentence, relative))
    if not demos:
        raise SourceError(f"{path}: no annotated demos")
    return demos


def parse_sentence(sentence: str, task: int, where: str) -> tuple[str, str, str]:
    """(action, object, descriptor) of an ASOR sentence such as "push blue box from left to right"."""
    if not sentence or not sentence.isascii():
        raise SourceError(f"{where}: the sentence {sentence!r} must be non-empty ASCII")
    words = sentence.lower().split()
    action = VERBS.get(words[0])
    objects = [w for w in words if w in OBJECTS]
    descriptors = [w for w in words if w in DESCRIPTORS]
    if action != TASK_ACTIONS[task] or len(objects) != 1 or len(descriptors) != 1:
        raise SourceError(
            f"{where}: the sentence {sentence!r} must be '{next(v for v, a in VERBS.items() if a == TASK_ACTIONS[task])} "
            f"<colour> <object>' for task {task} with one of the objects {sorted(OBJECTS)} and colours {sorted(DESCRIPTORS)}"
        )
    return action, objects[0], descriptors[0]


def demo_cameras(root: Path, demo: Demo) -> tuple[int, ...]:
    """The camera numbers of ``demo``'s ``robot`` folder."""
    robot = root / str(demo.task) / demo.dem / "robot"
    if not robot.is_dir():
        raise SourceError(f"{robot}: missing (demo {demo.dem} of {demo.annotation})")
    cameras = sorted(int(m.group(1)) for p in inside(root, robot).iterdir() if (m := CAMERA.match(p.name)))
    if not cameras:
        raise SourceError(f"{robot}: no camera-N folders")
    return tuple(cameras)


# ---------------------------------------------------------------- one demo


def demo_records(indices: Sequence[int], *, root: Path, demos: Sequence[Demo], cameras: Sequence[int], tolerance,
                 resize) -> Iterator:
    """The records of ``demos[i]`` for ``i`` in ``indices`` (runs in shard workers)."""
    for index in indices:
        yield demo_record(root, demos[index], cameras, tolerance, resize)


def demo_record(root: Path, demo: Demo, cameras: Sequence[int], tolerance: float | None, resize):
    from lerobot_lang.envs.episode import EpisodeRecord

    if tuple(demo_cameras(root, demo)) != tuple(cameras):
        raise SourceError(f"{root / str(demo.task) / demo.dem / 'robot'}: cameras {demo_cameras(root, demo)} differ "
                          f"from the first demo's {tuple(cameras)}")  # fmt: skip
    joints = read_joints(root, demo)
    tolerance = default_tolerance(joints[:, 0]) if tolerance is None else tolerance
    images = [camera_images(root, demo, camera) for camera in cameras]
    chosen = [match_images(joints[:, 0], camera, tolerance) for camera in images]
    keep = np.all([files != "" for files in chosen], axis=0)
    if not keep.any():
        raise SourceError(f"{root / str(demo.task) / f'{demo.dem}-joints.npy'}: no joint row has an image in every "
                          f"camera within {tolerance:g} timestamp units")  # fmt: skip
    commands = joints[keep][:, STATE_ORDER].astype(np.float32)
    frames = {"observation.state": commands, "action": np.concatenate([commands[1:], commands[-1:]])}
    for camera, files in zip(cameras, chosen, strict=True):
        frames[f"observation.images.camera_{camera}"] = read_images(files[keep], resize)
    action, obj, descriptor = parse_sentence(demo.sentence, demo.task, demo.annotation)
    spec = TaskSpec(action=action, target_index=0, target={"kind": obj, "color": descriptor})
    return EpisodeRecord(
        frames=frames,
        task=demo.sentence,
        spec=spec.to_dict(),
        info={
            "asor_task": demo.task,
            "demo": demo.dem,
            "user": int(joints[0, 2]),
            "object_id": OBJECTS[obj],
            "descriptor_id": DESCRIPTORS[descriptor],
            "annotation": demo.annotation,
            "timestamps": joints[keep, 0].tolist(),
            "tolerance": float(tolerance),
            "dropped_rows": int((~keep).sum()),
            "unused_images": sum(len(camera) - len(set(files[keep])) for camera, files in zip(images, chosen, strict=True)),
            "last_action": "the last frame's action is its own state",
        },
    )


def read_joints(root: Path, demo: Demo) -> np.ndarray:
    """``<dem>-joints.npy`` as finite float64 [N, 10] rows with increasing timestamps of this task."""
    path = root / str(demo.task) / f"{demo.dem}-joints.npy"
    if not path.is_file():
        raise SourceError(f"{path}: missing (demo {demo.dem} of {demo.annotation})")
    try:
        joints = np.load(inside(root, path), allow_pickle=False)
    except (ValueError, OSError, EOFError) as error:
        raise SourceError(f"{path}: not a readable .npy array ({error})") from error
    if joints.ndim != 2 or joints.shape[1] != JOINT_COLUMNS or len(joints) < 1 or joints.dtype.kind not in "iuf":
        raise SourceError(f"{path}: expected numeric rows [timestamp, task, user, 7 commands] ({JOINT_COLUMNS} "
                          f"columns), got {joints.dtype}{list(joints.shape)}")  # fmt: skip
    joints = joints.astype(np.float64)
    if not np.isfinite(joints).all():
        raise SourceError(f"{path}: row {int(np.argwhere(~np.isfinite(joints))[0][0])} has a non-finite value")
    if (row := first_row_beyond_float32(joints)) is not None:
        raise SourceError(f"{path}: row {row} has a value beyond float32's range (|x| > {FLOAT32_MAX:.3g}; the "
                          "dataset stores float32)")
    if (joints[:, 1] != demo.task).any():
        raise SourceError(f"{path}: column 'task' is not {demo.task} in row {int(np.argmax(joints[:, 1] != demo.task))}")
    steps = np.diff(joints[:, 0])
    if (steps <= 0).any():
        row = int(np.argmax(steps <= 0)) + 1
        raise SourceError(f"{path}: column 'timestamp' does not increase at row {row} ({joints[row - 1, 0]:g} -> {joints[row, 0]:g})")
    return joints


def default_tolerance(timestamps: np.ndarray) -> float:
    """Half the median spacing of the joint timestamps (0 for a single row: exact match only)."""
    return float(np.median(np.diff(timestamps)) / 2) if len(timestamps) > 1 else 0.0


def camera_images(root: Path, demo: Demo, camera: int) -> dict[float, Path]:
    """``timestamp -> jpg`` of one camera folder."""
    folder = root / str(demo.task) / demo.dem / "robot" / f"camera-{camera}"
    images = {}
    for path in sorted(folder.iterdir()):
        if path.suffix.lower() != ".jpg":
            continue
        inside(root, path)
        try:
            stamp = float(path.stem)
        except ValueError:
            raise SourceError(f"{path}: image names must be timestamps (<number>.jpg)") from None
        images[stamp] = path
    return images


def match_images(timestamps: np.ndarray, images: dict[float, Path], tolerance: float) -> np.ndarray:
    """For each joint row the path of the nearest image within ``tolerance``, or "" (ties: the earlier image)."""
    if not images:
        return np.full(len(timestamps), "", dtype=object)
    stamps = np.array(sorted(images), dtype=np.float64)
    paths = np.array([str(images[s]) for s in stamps], dtype=object)
    after = np.searchsorted(stamps, timestamps).clip(0, len(stamps) - 1)
    before = (after - 1).clip(0, len(stamps) - 1)
    nearest = np.where(np.abs(stamps[before] - timestamps) <= np.abs(stamps[after] - timestamps), before, after)
    return np.where(np.abs(stamps[nearest] - timestamps) <= tolerance, paths[nearest], "")


def read_images(paths: Sequence[str], resize: tuple[int, int] | None) -> np.ndarray:
    """The JPEGs as RGB uint8 [T, H, W, 3]; all of one size (after ``resize`` = (h, w))."""
    import cv2

    frames, shape = [], None
    for path in paths:
        image = cv2.imread(path, cv2.IMREAD_COLOR)
        if image is None:
            raise SourceError(f"{path}: not a readable JPEG image")
        if resize:
            image = cv2.resize(image, (resize[1], resize[0]), interpolation=cv2.INTER_AREA)
        if shape is not None and image.shape != shape:
            raise SourceError(f"{path}: image is {image.shape[1]}x{image.shape[0]}, the camera's others {shape[1]}x{shape[0]}")
        shape = image.shape
        frames.append(image[..., ::-1])
    return np.stack(frames)
