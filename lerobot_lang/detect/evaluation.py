"""Scoring a detector against the sim's oracle rows on unseen scenes (issue 18).

Each scene is a ``lang_tabletop`` reset at eval seed 100,000 + i (never a build seed) under a bench
protocol (``benign``, ``illumination``, ...); its top-camera frame goes through the detector and
its oracle rows are the truth. As the seed counts it, an object is **detected correctly** when a
detection of its class overlaps its box with IoU >= 0.5 (greedy, best score first, each detection
used once): ``accuracy`` is the share of the true objects found so. Per class: precision, recall and
VOC's all-point average precision at IoU 0.5 (detections ranked by their heat); ``mAP@0.5`` is the
mean over the classes present. Latency: milliseconds per frame at batch 1 on one torch thread.
"""

from __future__ import annotations

import time

import numpy as np
import torch

from lerobot_lang.detect.model import HeatmapDetector, decode
from lerobot_lang.policies.common.constants import OBJECT_ROW_DIM

EVAL_SEED = 100_000
IOU = 0.5


def iou(a: np.ndarray, b: np.ndarray) -> float:
    """IoU of two [ymin, xmin, ymax, xmax] boxes."""
    h = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    w = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = h * w
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def true_objects(rows: np.ndarray) -> np.ndarray:
    """The rows (K, 5) that hold a box."""
    rows = rows.reshape(-1, OBJECT_ROW_DIM)
    return rows[rows[:, 3] > rows[:, 1]]


def match(predicted: np.ndarray, scores: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(per prediction: matched a true object of its class at IoU >= 0.5; per true object: found)."""
    used = np.zeros(len(truth), dtype=bool)
    correct = np.zeros(len(predicted), dtype=bool)
    for i in np.argsort(-scores):
        best, best_iou = -1, IOU
        for j, t in enumerate(truth):
            if used[j] or int(t[0]) != int(predicted[i, 0]):
                continue
            overlap = iou(predicted[i, 1:], t[1:])
            if overlap >= best_iou:
                best, best_iou = j, overlap
        if best >= 0:
            used[best] = correct[i] = True
    return correct, used


def average_precision(correct: np.ndarray, scores: np.ndarray, n_true: int) -> float:
    """VOC's all-point interpolated AP of ranked detections."""
    if n_true == 0:
        return float("nan")
    order = np.argsort(-scores)
    hits = correct[order].astype(float)
    recall = np.cumsum(hits) / n_true
    precision = np.cumsum(hits) / np.arange(1, len(hits) + 1)
    recall = np.concatenate([[0.0], recall, [recall[-1] if len(recall) else 0.0]])
    precision = np.concatenate([[1.0], precision, [0.0]])
    precision = np.maximum.accumulate(precision[::-1])[::-1]
    return float(np.sum((recall[1:] - recall[:-1]) * precision[1:]))


def scene_frames(n_scenes: int, protocol: str, camera_size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """(frames (n, H, W, 3) uint8, oracle rows (n, 30)) of ``n_scenes`` unseen scenes under ``protocol``."""
    from tqdm import tqdm

    from lerobot_lang.envs import LangTabletopEnv
    from lerobot_lang.tasks import bench_protocol

    env = LangTabletopEnv("pick", camera_size=camera_size, protocol=bench_protocol(protocol))
    frames, rows = [], []
    for i in tqdm(range(n_scenes), desc=f"scenes ({protocol})", unit="scene"):
        obs, _ = env.reset(seed=EVAL_SEED + i)
        frames.append(obs["pixels"]["top"])
        rows.append(obs["objects"])
    env.close()
    return np.stack(frames), np.stack(rows)


def detections_with_scores(model: HeatmapDetector, frames: torch.Tensor) -> tuple[np.ndarray, np.ndarray]:
    """Rows (B, K, 5) and each row's heat (B, K) (0 for an empty row)."""
    with torch.no_grad():
        x = frames.permute(0, 3, 1, 2).float() / 255
        heat, size, offset = model(x)  # one forward: the rows and their scores from the same heads
        rows = decode(heat, size, offset, model.config)
        scores = torch.sigmoid(heat).amax(dim=1)  # (B, h, w): the best class's heat of each cell
        h, w = scores.shape[-2:]
        cy = ((rows[..., 1] + rows[..., 3]) / 2 * h).long().clamp(0, h - 1)
        cx = ((rows[..., 2] + rows[..., 4]) / 2 * w).long().clamp(0, w - 1)
        picked = scores[torch.arange(len(rows))[:, None], cy, cx]
        picked = torch.where(rows[..., 3] > rows[..., 1], picked, torch.zeros_like(picked))
    return rows.numpy(), picked.numpy()


def score_detector(model: HeatmapDetector, frames: np.ndarray, truth_rows: np.ndarray, batch: int = 64) -> dict:
    """Accuracy, per-class precision / recall / AP and mAP@0.5 of ``model`` on frames with oracle rows."""
    predicted, scores = [], []
    for i in range(0, len(frames), batch):
        rows, s = detections_with_scores(model, torch.from_numpy(frames[i:i + batch]))
        predicted.append(rows)
        scores.append(s)
    predicted, scores = np.concatenate(predicted), np.concatenate(scores)
    per_class: dict[int, dict] = {}
    found = n_true = 0
    for rows, s, truth in zip(predicted, scores, truth_rows, strict=True):
        keep = rows[:, 3] > rows[:, 1]
        rows, s, truth = rows[keep], s[keep], true_objects(truth)
        correct, hit = match(rows, s, truth)
        found, n_true = found + int(hit.sum()), n_true + len(truth)
        for c in map(int, set(rows[:, 0].astype(int)) | set(truth[:, 0].astype(int))):
            entry = per_class.setdefault(c, {"correct": [], "scores": [], "n_true": 0, "found": 0})
            mine = rows[:, 0].astype(int) == c
            entry["correct"] += correct[mine].tolist()
            entry["scores"] += s[mine].tolist()
            entry["n_true"] += int((truth[:, 0].astype(int) == c).sum())
            entry["found"] += int(hit[truth[:, 0].astype(int) == c].sum())
    classes = {}
    for c, e in sorted(per_class.items()):
        correct, s = np.array(e["correct"], dtype=bool), np.array(e["scores"], dtype=float)
        classes[c] = {"true": e["n_true"], "detections": len(correct),
                      "precision": float(correct.mean()) if len(correct) else float("nan"),
                      "recall": e["found"] / e["n_true"] if e["n_true"] else float("nan"),
                      "ap50": average_precision(correct, s, e["n_true"])}
    aps = [v["ap50"] for v in classes.values() if v["true"]]
    return {"scenes": len(frames), "objects": n_true, "accuracy": found / n_true if n_true else float("nan"),
            "mAP50": float(np.mean(aps)) if aps else float("nan"), "classes": classes}


def latency_ms(model: HeatmapDetector, frame: np.ndarray, repeats: int = 50) -> float:
    """Median milliseconds of ``model.detect`` on one uint8 frame, one torch thread."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        x = torch.from_numpy(frame[None])
        for _ in range(5):
            model.detect(x)
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            model.detect(x)
            times.append(time.perf_counter() - start)
    finally:
        torch.set_num_threads(threads)
    return float(np.median(times) * 1e3)
