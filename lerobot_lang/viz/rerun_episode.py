"""An episode of a lerobot-lang dataset as a rerun ``.rrd``: lerobot-dataset-viz plus our extras.

The frames are logged by lerobot's own ``lerobot.scripts.lerobot_dataset_viz.visualize_dataset``
(the camera keys, ``state``, ``action``; timelines ``frame_index`` and ``timestamp``). lerobot
0.6.1's function runs the dataset through a torch ``DataLoader`` whose default collate fails on the
language columns (``language_persistent`` / ``language_events``: None fields, ragged lists), so it
gets a :class:`WithoutLanguage` view of the ``LeRobotDataset``, whose items lack those columns.

``visualize_dataset`` leaves its global recording streaming into the ``.rrd``; on the same
recording and timelines we then add:

* ``observation.images.top/detections``: LP's detection rows as 2-D boxes, labelled and coloured
  by object class (an ``AnnotationContext``); the rows come from the ``top`` camera;
* ``language/task``, ``language/subtask``, ``language/interjection``: text logs at the frames where
  they apply, and ``language/task_aug`` / ``language/spec`` as static documents (all from
  the dataset's task specs, :mod:`lerobot_lang.sidecar`);
* optionally ``action/pred`` (a policy's predicted actions, drawn in the ``action`` plot) and
  ``attention`` (its weight per detection row, as a bar chart and in the box labels);

and finally our blueprint (cameras with their detections, a text-log view of ``language``, the
``action`` / ``state`` plots, the paraphrases and the task spec), which replaces lerobot's.

:func:`check_episode` validates ``root`` and the episode index by reading ``meta/info.json`` only
(no torch / lerobot import), so the CLI reports bad input at once.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from lerobot_lang import sidecar
from lerobot_lang.errors import InputError
from lerobot_lang.language.catalog import RGBA, object_from_class_id
from lerobot_lang.policies.common.constants import (
    N_CLASS_IDS as NUM_CLASSES,  # 0 = none, 1..20 bowls, 21..23 cups
)
from lerobot_lang.policies.common.constants import OBJECT_ROW_DIM
from lerobot_lang.policies.common.constants import OBS_OBJECTS as OBJECTS_KEY
from lerobot_lang.policies.common.constants import (
    TOP_CAMERA as DETECTION_CAMERA,  # the oracle detector's camera
)


class VizInputError(InputError):
    """``root`` is not a LeRobot dataset, or it has no such episode."""


class WithoutLanguage:
    """A ``LeRobotDataset`` as lerobot's ``visualize_dataset`` uses it, minus the language columns.

    ``visualize_dataset`` (lerobot 0.6.1) reads ``repo_id``, ``meta`` (``camera_keys``,
    ``depth_keys``, ``stats``), ``features``, ``depth_output_unit``, ``len()`` and items (through a
    ``DataLoader``); any other attribute is the wrapped dataset's.
    """

    def __init__(self, dataset):
        from lerobot.datasets.language import LANGUAGE_COLUMNS

        self.dataset = dataset
        self.dropped = frozenset(LANGUAGE_COLUMNS)

    @property
    def repo_id(self) -> str:
        return self.dataset.repo_id

    @property
    def meta(self):
        return self.dataset.meta

    @property
    def features(self) -> dict:
        return self.dataset.features

    @property
    def depth_output_unit(self):
        return self.dataset.depth_output_unit

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitem__(self, index) -> dict:
        return {key: value for key, value in self.dataset[index].items() if key not in self.dropped}

    def __getattr__(self, name: str):
        if name == "dataset":  # not set yet (e.g. while unpickling): no recursion
            raise AttributeError(name)
        return getattr(self.dataset, name)


def check_episode(root: Path, episode_index: int) -> dict:
    """Return ``root``'s ``meta/info.json``; raise :class:`VizInputError` if the episode is not there."""
    info_path = Path(root) / "meta" / "info.json"
    if not Path(root).is_dir():
        raise VizInputError(f"dataset root {root} does not exist or is not a directory")
    if not info_path.is_file():
        raise VizInputError(f"{root} is not a LeRobot dataset (no meta/info.json)")
    try:
        info = json.loads(info_path.read_text(encoding="utf-8"))
        total = int(info["total_episodes"])
    except (ValueError, KeyError, TypeError) as error:
        raise VizInputError(f"{info_path} is not a LeRobot info.json ({error})") from error
    if not 0 <= episode_index < total:
        raise VizInputError(f"episode {episode_index} is out of range: {root} has episodes 0..{total - 1}")
    return info


def record_episode(
    root: Path,
    episode_index: int = 0,
    out_dir: Path | None = None,
    repo_id: str | None = None,
    predicted_actions: np.ndarray | None = None,
    attention: np.ndarray | None = None,
    compress_images: bool = False,
    phase: np.ndarray | None = None,
) -> Path:
    """Write ``<out_dir>/<repo_id with / -> _>_episode_<i>.rrd`` and return its path.

    ``out_dir`` defaults to the folder that holds ``root``. ``predicted_actions`` is
    ``(frames, action dim)``, ``attention`` ``(frames, detection rows)``. ``compress_images`` logs
    JPEG frames (lerobot's ``--display-compressed-images``): a smaller file, lossy images.
    """
    import rerun as rr
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.scripts.lerobot_dataset_viz import get_feature_names, visualize_dataset

    root = Path(root)
    check_episode(root, episode_index)
    out_dir = Path(out_dir) if out_dir is not None else root.resolve().parent
    dataset = LeRobotDataset(repo_id or sidecar.repo_id(root), root=root, episodes=[episode_index],
                             video_backend="pyav")
    timestamps = np.array([float(t) for t in dataset.hf_dataset["timestamp"]])
    predicted_actions = _per_frame(predicted_actions, "predicted_actions", len(timestamps))
    attention = _per_frame(attention, "attention", len(timestamps))
    phase = _per_frame(None if phase is None else np.asarray(phase)[:, None], "phase", len(timestamps))

    rrd = visualize_dataset(WithoutLanguage(dataset), episode_index=episode_index, save=True, output_dir=out_dir,
                            num_workers=0, display_compressed_images=compress_images)
    # visualize_dataset's rr.save() left the global recording streaming into `rrd`.
    names = {key: get_feature_names(dataset, key) for key in ("action", "observation.state") if key in dataset.features}
    if "action" in names:
        rr.log("action", rr.SeriesLines(names=names["action"]), static=True)
    if "observation.state" in names:
        rr.log("state", rr.SeriesLines(names=names["observation.state"]), static=True)
    cams = list(dataset.meta.camera_keys)
    if OBJECTS_KEY in dataset.features and cams:
        camera = DETECTION_CAMERA if DETECTION_CAMERA in cams else cams[0]
        objects = np.stack([np.asarray(rows, dtype=np.float32) for rows in dataset.hf_dataset[OBJECTS_KEY]])
        _log_detections(rr, camera, objects, dataset.meta.features[camera]["shape"], timestamps, attention)
    entry = sidecar.episode_entry(root, episode_index)
    if entry is not None:
        _log_language(rr, entry, timestamps)
    if predicted_actions is not None:
        pred_names = [f"pred_{n}" for n in names.get("action", range(predicted_actions.shape[1]))]
        _log_series(rr, "action/pred", predicted_actions, pred_names, timestamps)
    if attention is not None:
        for t, weights in enumerate(attention):
            _set_frame(rr, t, timestamps)
            rr.log("attention", rr.BarChart(weights))
    if phase is not None:
        _log_series(rr, "policy/phase", phase, ["phase"], timestamps)
    rr.send_blueprint(_blueprint(dataset, cams, with_attention=attention is not None))
    rr.get_global_data_recording().flush()
    rr.disconnect()
    return Path(rrd)


def class_name(class_id: int) -> str:
    return object_from_class_id(class_id).name if 1 <= class_id < NUM_CLASSES else "other"


def _annotation_context(rr):
    classes = [(0, "other", (128, 128, 128))]
    for class_id in range(1, NUM_CLASSES):
        color = RGBA[object_from_class_id(class_id).color]
        classes.append((class_id, class_name(class_id), tuple(int(round(255 * c)) for c in color[:3])))
    return rr.AnnotationContext(classes)


def _per_frame(values: np.ndarray | None, name: str, frames: int) -> np.ndarray | None:
    if values is None:
        return None
    values = np.asarray(values, dtype=np.float32)
    if values.ndim != 2 or values.shape[0] != frames:
        raise ValueError(f"{name} must be (frames={frames}, n), got shape {values.shape}")
    return values


def _set_frame(rr, t: int, timestamps: np.ndarray) -> None:
    """The frame's time on visualize_dataset's timelines (position in the episode, parquet timestamp)."""
    rr.set_time("frame_index", sequence=int(t))
    rr.set_time("timestamp", timestamp=float(timestamps[t]))


def _log_detections(rr, cam: str, objects: np.ndarray, shape, timestamps: np.ndarray,
                    attention: np.ndarray | None) -> None:
    """Each frame's detection rows as boxes; ``objects`` is (T, 30) (or a rollout's older (T, 6, 5))."""
    h, w = shape[0], shape[1]
    entity = f"{cam}/detections"
    rr.log(entity, _annotation_context(rr), static=True)
    objects = np.asarray(objects, dtype=np.float32)
    for t, rows in enumerate(objects.reshape(len(objects), -1, OBJECT_ROW_DIM)):
        _set_frame(rr, t, timestamps)
        valid = rows[:, 3] > rows[:, 1]
        boxes = rows[valid][:, [2, 1, 4, 3]] * np.array([w, h, w, h])  # [ymin,xmin,ymax,xmax] -> XYXY px
        class_ids = rows[valid, 0].astype(int)
        labels = [class_name(c) for c in class_ids]
        if attention is not None:
            labels = [f"{label} {a:.2f}" for label, a in zip(labels, attention[t][valid], strict=True)]
        rr.log(entity, rr.Boxes2D(array=boxes, array_format=rr.Box2DFormat.XYXY, labels=labels, class_ids=class_ids))


def _log_language(rr, entry: dict, timestamps: np.ndarray) -> None:
    rr.log("language/task_aug", rr.TextDocument("\n".join(entry.get("task_aug", []))), static=True)
    rr.log("language/spec", rr.TextDocument(json.dumps(entry.get("spec", {}), indent=1), media_type="text/plain"),
           static=True)
    last = len(timestamps) - 1
    _set_frame(rr, 0, timestamps)
    rr.log("language/task", rr.TextLog(entry["task"]))
    for sub in entry.get("subtasks", []):
        _set_frame(rr, min(sub["start"], last), timestamps)
        rr.log("language/subtask", rr.TextLog(sub["text"]))
    for event in entry.get("interjections", []):
        _set_frame(rr, min(event["frame"], last), timestamps)
        rr.log("language/interjection", rr.TextLog(event["text"], level="WARN"))


def _log_series(rr, entity: str, values: np.ndarray, names: list[str], timestamps: np.ndarray) -> None:
    rr.log(entity, rr.SeriesLines(names=list(names)), static=True)
    for t, v in enumerate(values):
        _set_frame(rr, t, timestamps)
        rr.log(entity, rr.Scalars(v))


def _blueprint(dataset, cams: list[str], with_attention: bool):
    import rerun.blueprint as rrb

    left = [rrb.Spatial2DView(origin=c, name=c) for c in cams]
    left.append(rrb.TextLogView(origin="language", name="language"))
    right = [rrb.TimeSeriesView(origin="action", name="action"), rrb.TimeSeriesView(origin="state", name="state")]
    right += [rrb.TimeSeriesView(origin=k, name=k) for k in ("next.done", "next.reward", "next.success")
              if k in dataset.features]
    if with_attention:
        right.append(rrb.BarChartView(origin="attention", name="attention"))
    docs = rrb.Tabs(rrb.TextDocumentView(origin="language/task_aug", name="paraphrases"),
                    rrb.TextDocumentView(origin="language/spec", name="task spec"))
    return rrb.Blueprint(rrb.Horizontal(rrb.Vertical(*left), rrb.Vertical(*right, docs)))
