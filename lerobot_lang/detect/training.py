"""Training the heat-map detector on a LeRobot dataset's frames and its ``observation.objects`` rows.

The labels are free: every frame of a sim build carries the oracle's detection rows. Every
``frame_stride``-th frame of each episode is read once into memory (uint8), and each step draws a
batch with the augmentations that the illumination protocol calls for (per-channel gains and a
brightness shift, ``colour_jitter``) and a horizontal flip. Targets are CenterNet's: a Gaussian peak
per object on its class's heat-map (sigma a sixth of the box in cells, at least half a cell), the
box size and the centre's offset at the peak's cell; the loss is CenterNet's focal loss plus the L1
of size and offset at the peaks.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from lerobot_lang.detect.model import (
    DetectorConfig,
    HeatmapDetector,
    load_detector,
    save_detector,
)
from lerobot_lang.errors import InputError
from lerobot_lang.policies.common.constants import (
    N_DETECTIONS,
    OBJECT_ROW_DIM,
    OBS_OBJECTS,
    TOP_CAMERA,
)


@dataclass
class TrainingSettings:
    steps: int = 3000
    """Optimizer steps (the run also stops at ``minutes``)."""
    minutes: float | None = None
    """A wall-clock budget; the model is saved when it runs out."""
    batch_size: int = 32
    """Frames a step."""
    lr: float = 2e-3
    """Adam learning rate."""
    frame_stride: int = 4
    """Every k-th frame of each episode is a training frame (consecutive frames are near copies)."""
    colour_jitter: float = 0.3
    """Per-channel gains drawn from 1 +- this, and a brightness shift of +- a third of it."""
    seed: int = 0
    """Batch order and augmentations."""
    camera_key: str = TOP_CAMERA
    """The camera whose frames the rows describe."""


def read_frames_and_rows(root: Path, camera_key: str, frame_stride: int) -> tuple[torch.Tensor, torch.Tensor]:
    """(frames (N, H, W, 3) uint8, rows (N, 6, 5) float32) of every ``frame_stride``-th frame of ``root``."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
    from tqdm import tqdm

    import lerobot_policy_lang  # noqa: F401  (the frame cache backend)

    meta = LeRobotDatasetMetadata("local/detect", root=root)
    for key, why in ((camera_key, "a camera"), (OBS_OBJECTS, "the detection rows")):
        if key not in meta.features:
            raise InputError(f"{root}: the dataset has no {key!r} ({why}); the detector trains on a camera and "
                             f"{OBS_OBJECTS} (any lerobot-lang build sim dataset has both)")
    dataset = LeRobotDataset("local/detect", root=root, video_backend="frame_cache")
    frame_index = np.asarray(dataset.hf_dataset["frame_index"])
    chosen = np.flatnonzero(frame_index % frame_stride == 0)
    if not len(chosen):
        raise InputError(f"{root}: no frames to train on")
    frames, rows = [], []
    for i in tqdm(chosen.tolist(), desc="reading frames", unit="frame"):
        item = dataset[i]
        frames.append((item[camera_key].clamp(0, 1) * 255).round().to(torch.uint8).permute(1, 2, 0))
        rows.append(item[OBS_OBJECTS].reshape(-1, OBJECT_ROW_DIM)[:N_DETECTIONS].float())
    return torch.stack(frames), torch.stack(rows)


def targets(rows: torch.Tensor, config: DetectorConfig) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """CenterNet targets of detection rows (B, K, 5): heat (B, C, h, w), size and offset (B, 2, h, w)
    in cells, and the mask (B, h, w) of the cells that hold an object's centre."""
    b = rows.shape[0]
    h, w = config.image_size[0] // config.stride, config.image_size[1] // config.stride
    heat = torch.zeros(b, config.n_classes, h, w)
    size = torch.zeros(b, 2, h, w)
    offset = torch.zeros(b, 2, h, w)
    mask = torch.zeros(b, h, w, dtype=torch.bool)
    ys, xs = torch.arange(h).float()[:, None], torch.arange(w).float()[None, :]
    for i, k in (rows[..., 3] > rows[..., 1]).nonzero().tolist():  # rows with a box
        cls, y0, x0, y1, x1 = rows[i, k].tolist()
        cy, cx, bh, bw = (y0 + y1) / 2 * h, (x0 + x1) / 2 * w, (y1 - y0) * h, (x1 - x0) * w
        iy, ix = min(int(cy), h - 1), min(int(cx), w - 1)
        sy, sx = max(0.5, bh / 6), max(0.5, bw / 6)
        peak = torch.exp(-((ys - iy) ** 2) / (2 * sy**2) - ((xs - ix) ** 2) / (2 * sx**2))
        heat[i, int(cls)] = torch.maximum(heat[i, int(cls)], peak)
        size[i, :, iy, ix] = torch.tensor([bh, bw])
        offset[i, :, iy, ix] = torch.tensor([cy - iy - 0.5, cx - ix - 0.5])
        mask[i, iy, ix] = True
    return heat, size, offset, mask


def focal_loss(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """CenterNet's penalty-reduced focal loss (alpha 2, beta 4), per object."""
    p = torch.sigmoid(logits).clamp(1e-4, 1 - 1e-4)
    positive = target >= 1 - 1e-6
    loss_pos = -((1 - p) ** 2 * torch.log(p))[positive].sum()
    loss_neg = -((1 - target) ** 4 * p**2 * torch.log(1 - p))[~positive].sum()
    return (loss_pos + loss_neg) / positive.sum().clamp(min=1)


def detector_loss(model: HeatmapDetector, frames: torch.Tensor, rows: torch.Tensor) -> dict[str, torch.Tensor]:
    heat_t, size_t, offset_t, mask = targets(rows, model.config)
    heat, size, offset = model(frames)
    at = mask[:, None].expand(-1, 2, -1, -1)
    n = mask.sum().clamp(min=1)
    terms = {"heat": focal_loss(heat, heat_t),
             "size": 0.1 * (size - size_t).abs()[at].sum() / n,
             "offset": (offset - offset_t).abs()[at].sum() / n}
    terms["loss"] = sum(terms.values())
    return terms


def augment(frames: torch.Tensor, rows: torch.Tensor, jitter: float, generator: torch.Generator
            ) -> tuple[torch.Tensor, torch.Tensor]:
    """Float frames (B, 3, H, W) with per-channel gains, a brightness shift and a random horizontal flip."""
    x = frames.permute(0, 3, 1, 2).float() / 255
    b = x.shape[0]
    gains = 1 + jitter * (2 * torch.rand(b, 3, 1, 1, generator=generator) - 1)
    shift = jitter / 3 * (2 * torch.rand(b, 1, 1, 1, generator=generator) - 1)
    x = (x * gains + shift).clamp(0, 1)
    flip = torch.rand(b, generator=generator) < 0.5
    x[flip] = x[flip].flip(-1)
    rows = rows.clone()
    flipped = rows[flip]
    has_box = flipped[..., 4] > flipped[..., 2]
    x0, x1 = flipped[..., 2].clone(), flipped[..., 4].clone()
    flipped[..., 2] = torch.where(has_box, 1 - x1, x0)
    flipped[..., 4] = torch.where(has_box, 1 - x0, x1)
    rows[flip] = flipped
    return x, rows


def train_detector(root: Path, out: Path, settings: TrainingSettings, config: DetectorConfig | None = None,
                   progress: bool = True, init: Path | None = None) -> dict:
    """Train on ``root``'s frames and rows and save the detector to ``out``; returns the run's summary.
    ``init``: a saved detector to start from (its config replaces ``config``)."""
    from tqdm import tqdm

    frames, rows = read_frames_and_rows(root, settings.camera_key, settings.frame_stride)
    torch.manual_seed(settings.seed)
    generator = torch.Generator().manual_seed(settings.seed)
    if init is not None:
        model = load_detector(init).train()
    else:
        model = HeatmapDetector(config or DetectorConfig(image_size=tuple(frames.shape[1:3]))).train()
    optimizer = torch.optim.Adam(model.parameters(), lr=settings.lr, fused=True)
    start, step, losses = time.perf_counter(), 0, []

    def share_done() -> float:  # the share of the run done: of its steps, or of its minutes when that is further
        done = step / settings.steps
        if settings.minutes is not None:
            done = max(done, (time.perf_counter() - start) / (settings.minutes * 60))
        return min(1.0, done)

    bar = tqdm(total=settings.steps, desc="training the detector", unit="step", disable=not progress)
    while share_done() < 1.0:
        for group in optimizer.param_groups:  # cosine decay over the run, by steps or by the clock
            group["lr"] = settings.lr * 0.5 * (1 + math.cos(math.pi * share_done()))
        pick = torch.randint(len(frames), (settings.batch_size,), generator=generator)
        x, y = augment(frames[pick], rows[pick], settings.colour_jitter, generator)
        terms = detector_loss(model, x, y)
        optimizer.zero_grad(set_to_none=True)
        terms["loss"].backward()
        optimizer.step()
        step += 1
        losses.append(terms["loss"].item())
        bar.update(1)
        bar.set_postfix(loss=f"{np.mean(losses[-50:]):.3f}")
    bar.close()
    seconds = time.perf_counter() - start
    summary = {"dataset": str(root), "frames": len(frames), "steps": step, "seconds": round(seconds, 1),
               "samples_per_s": round(step * settings.batch_size / max(seconds, 1e-9), 1),
               "final_loss": float(np.mean(losses[-50:])) if losses else math.nan,
               "settings": {k: v for k, v in vars(settings).items()},
               "init": str(init) if init is not None else None}
    save_detector(model.eval(), out, extra=summary)
    return summary
