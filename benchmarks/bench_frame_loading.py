"""Training-sample loading (issue 15, item 2), in one run on one core: a random ``LeRobotDataset.__getitem__``
of a video build decoded by lerobot's pyav backend (``video``), the same build read through the
decoded-frame cache (``frame_cache``: ``--dataset.video_backend=frame_cache``, :mod:`lerobot_lang.frame_cache`),
and the same build made with ``--image-storage png`` (``png``).

Both datasets are ``build sim`` of the same task, seed and camera size, so they hold the same frames
(the PNG one losslessly). Each is read the way ``lerobot-train`` reads it (``LeRobotDataset``, one
sample at a time in random order, ``num_workers=0``), after a warm-up (for the cache, after the
one-off decode of each video file, timed as ``frame_cache_fill_s``). Also the build time and size of
each, and the mean absolute pixel difference of the video frames.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_frame_loading.py [--episodes 20] [--samples 400]

Prints one JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from dataset_builders import IMAGE_STORAGES
from dataset_builders.sim import build_sim
from lerobot_lang import frame_cache

CAMERA = "observation.images.top"


def folder_mb(root: Path) -> float:
    return sum(p.stat().st_size for p in root.rglob("*") if p.is_file()) / 2**20


def time_random_samples(dataset: LeRobotDataset, indices: np.ndarray, warmup: int = 20) -> float:
    """Seconds per random ``__getitem__`` (mean over ``indices``, after ``warmup`` reads)."""
    for i in indices[:warmup]:
        dataset[int(i)]
    started = time.perf_counter()
    for i in indices:
        dataset[int(i)]
    return (time.perf_counter() - started) / len(indices)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="pick")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--samples", type=int, default=400)
    parser.add_argument("--camera-size", type=int, nargs=2, default=(128, 128))
    args = parser.parse_args()
    torch.set_num_threads(1)
    result: dict = {"task": args.task, "episodes": args.episodes, "samples": args.samples,
                    "camera_size": list(args.camera_size)}
    with tempfile.TemporaryDirectory() as tmp:
        os.environ[frame_cache.ENV_VAR] = str(Path(tmp) / "frame_cache")
        frame_cache.install()
        datasets = {}
        for storage in IMAGE_STORAGES:
            started = time.perf_counter()
            root = build_sim(args.task, args.episodes, 0, Path(tmp) / storage, camera_size=tuple(args.camera_size),
                             image_storage=storage).out
            result[f"{storage}_build_s"] = round(time.perf_counter() - started, 1)
            result[f"{storage}_mb"] = round(folder_mb(root), 2)
            datasets[storage] = LeRobotDataset(f"local/{storage}", root=root, video_backend="pyav")
        datasets["frame_cache"] = LeRobotDataset("local/video", root=datasets["video"].root,
                                                 video_backend=frame_cache.BACKEND)
        started = time.perf_counter()
        for video in sorted(Path(datasets["video"].root).glob("videos/**/*.mp4")):
            frame_cache.cached_frames(video)
        result["frame_cache_fill_s"] = round(time.perf_counter() - started, 2)
        indices = np.random.default_rng(0).permutation(len(datasets["video"]))[: args.samples]
        for storage, dataset in datasets.items():
            seconds = time_random_samples(dataset, indices)
            result[f"{storage}_ms_per_sample"] = round(seconds * 1e3, 3)
            result[f"{storage}_samples_per_s"] = round(1 / seconds, 1)
        for arm in ("png", "frame_cache"):
            result[f"{arm}_over_video"] = round(result[f"{arm}_samples_per_s"] / result["video_samples_per_s"], 2)
        result["frame_cache_equals_video"] = all(
            torch.equal(datasets["video"][int(i)][CAMERA], datasets["frame_cache"][int(i)][CAMERA]) for i in indices[:50])
        diffs = [(datasets["video"][int(i)][CAMERA] - datasets["png"][int(i)][CAMERA]).abs().mean().item() * 255
                 for i in indices[:50]]
        result["video_mean_abs_pixel_error"] = round(float(np.mean(diffs)), 2)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
