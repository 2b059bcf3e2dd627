"""An episode of a lerobot-lang dataset as a rerun ``.rrd``, on lerobot-dataset-viz's timelines.

We log what lerobot's ``visualize_dataset`` logs, under the same entity paths and timelines (the
camera keys, ``state``, ``action``; ``frame_index`` and ``timestamp``), and add:

* ``observation.images.<cam>/detections``: LP's detection rows as labelled 2-D boxes;
* ``language/task``, ``language/subtask``, ``language/interjection``: text logs at the frames where
  they apply, and ``language/task_aug`` / ``language/spec`` as static documents;
* optionally ``action/pred`` (a policy's predicted actions) and
  ``observation.images.<cam>/attention`` (its attention over the detection rows).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from lerobot_lang.language.catalog import object_from_class_id

OBJECTS_KEY = "observation.objects"


def class_name(class_id: int) -> str:
    return object_from_class_id(class_id).name if 1 <= class_id <= 23 else "other"


def record_episode(root: Path, episode_index: int = 0, out_dir: Path | None = None, repo_id: str | None = None,
                   predicted_actions: np.ndarray | None = None, attention: np.ndarray | None = None) -> Path:
    """Write ``<out_dir>/<repo_id>_episode_<i>.rrd`` and return its path."""
    import rerun as rr
    import rerun.blueprint as rrb
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = Path(root)
    out_dir = Path(out_dir or root.parent)
    out_dir.mkdir(parents=True, exist_ok=True)
    repo_id = repo_id or f"local/{root.name}"
    ds = LeRobotDataset(repo_id, root=root, episodes=[episode_index], video_backend="pyav")
    cams = list(ds.meta.camera_keys)
    rrd = out_dir / f"{repo_id.replace('/', '_')}_episode_{episode_index}.rrd"
    # lerobot's visualize_dataset cannot be reused here: its DataLoader's default collate fails on
    # the language columns (None fields, ragged event lists) in lerobot 0.6.1.
    rr.init(f"{repo_id}/episode_{episode_index}", spawn=False)
    rr.save(str(rrd), default_blueprint=_blueprint(rrb, cams))
    _log_frames(rr, ds, cams)
    entry = _episode_entry(root, episode_index)
    objects = _episode_column(ds, OBJECTS_KEY)
    if objects is not None:
        for cam in cams:
            _log_detections(rr, cam, objects, ds.meta.features[cam]["shape"], attention)
    if entry is not None:
        _log_language(rr, entry, ds.fps)
    if predicted_actions is not None:
        _log_series(rr, "action/pred", np.asarray(predicted_actions), ds.fps)
    rr.get_global_data_recording().flush()
    rr.disconnect()
    return Path(rrd)


def _log_frames(rr, ds, cams: list[str]) -> None:
    """Camera images, ``action`` and ``state``, as lerobot-dataset-viz logs them."""
    from tqdm import tqdm

    names = ds.meta.features["action"].get("names")
    rr.log("action", rr.SeriesLines(names=names), static=True)
    rr.log("state", rr.SeriesLines(names=ds.meta.features["observation.state"].get("names")), static=True)
    for i in tqdm(range(len(ds)), desc="rerun", leave=False):
        item = ds[i]
        rr.set_time("frame_index", sequence=int(item["frame_index"]))
        rr.set_time("timestamp", timestamp=float(item["timestamp"]))
        for cam in cams:
            rr.log(cam, rr.Image((item[cam].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)))
        rr.log("action", rr.Scalars(item["action"].numpy()))
        rr.log("state", rr.Scalars(item["observation.state"].numpy()))


def _episode_entry(root: Path, episode_index: int) -> dict | None:
    path = root / "meta" / "lerobot_lang" / "episodes.jsonl"
    if not path.exists():
        return None
    for line in path.read_text().splitlines():
        entry = json.loads(line)
        if entry["episode_index"] == episode_index:
            return entry
    return None


def _episode_column(ds, key: str) -> np.ndarray | None:
    if key not in ds.meta.features:
        return None
    return np.stack([np.asarray(v, dtype=np.float32) for v in ds.hf_dataset[key]])


def _set_frame(rr, t: int, fps: int) -> None:
    rr.set_time("frame_index", sequence=int(t))
    rr.set_time("timestamp", timestamp=t / fps)


def _log_detections(rr, cam: str, objects: np.ndarray, shape, attention: np.ndarray | None) -> None:
    h, w = shape[0], shape[1]
    for t, rows in enumerate(objects):
        _set_frame(rr, t, 20)
        valid = rows[:, 3] > rows[:, 1]
        boxes = rows[valid][:, [2, 1, 4, 3]] * np.array([w, h, w, h])  # [ymin,xmin,ymax,xmax] -> XYXY px
        labels = [class_name(int(c)) for c in rows[valid, 0]]
        if attention is not None:
            labels = [f"{lab} {a:.2f}" for lab, a in zip(labels, attention[t][valid], strict=True)]
        rr.log(f"{cam}/detections", rr.Boxes2D(array=boxes, array_format=rr.Box2DFormat.XYXY, labels=labels,
                                               class_ids=rows[valid, 0].astype(int)))


def _log_language(rr, entry: dict, fps: int) -> None:
    rr.log("language/task_aug", rr.TextDocument("\n".join(entry.get("task_aug", []))), static=True)
    rr.log("language/spec", rr.TextDocument(json.dumps(entry.get("spec", {}), indent=1), media_type="text/plain"),
           static=True)
    _set_frame(rr, 0, fps)
    rr.log("language/task", rr.TextLog(entry["task"]))
    for sub in entry.get("subtasks", []):
        _set_frame(rr, sub["start"], fps)
        rr.log("language/subtask", rr.TextLog(sub["text"]))
    for event in entry.get("interjections", []):
        _set_frame(rr, event["frame"], fps)
        rr.log("language/interjection", rr.TextLog(event["text"], level="WARN"))


def _log_series(rr, entity: str, values: np.ndarray, fps: int) -> None:
    rr.log(entity, rr.SeriesLines(names=[f"pred_{i}" for i in range(values.shape[1])]), static=True)
    for t, v in enumerate(values):
        _set_frame(rr, t, fps)
        rr.log(entity, rr.Scalars(v))


def _blueprint(rrb, cams: list[str]):
    return rrb.Blueprint(rrb.Horizontal(
        rrb.Vertical(*[rrb.Spatial2DView(origin=c, name=c) for c in cams],
                     rrb.TextLogView(origin="language", name="language")),
        rrb.Vertical(rrb.TimeSeriesView(origin="action", name="action"),
                     rrb.TimeSeriesView(origin="state", name="state"),
                     rrb.TextDocumentView(origin="language/task_aug", name="paraphrases")),
    ))
