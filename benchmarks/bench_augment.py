"""ASOR compositing throughput at 128x128 on one core: the batched compositor vs a PIL per-image paste.

Both produce the same three composited streams per frame (O_DA = demo + distractors, O_EA = empty +
target, O_EAC = empty + distractors + target) from the same prepared (rotated, perspective-warped)
ASOR cut-outs, drawn once per episode as the converter does; only the pasting differs:

* batched: ``compositing.prepare_pastes`` once per episode (each sprite warped once and cropped to
  its non-transparent pixels), then ``composite`` over all frames at once, as ``asor.episode_streams``;
* PIL: for every frame and stream, ``Image.paste`` of each sprite with its alpha as the mask.

Run pinned to one core, e.g.::

    taskset -c 0 .venv/bin/python benchmarks/bench_augment.py --episodes 20 --frames 100
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import cv2
import numpy as np
import torch
from PIL import Image

from lerobot_lang.augment.asor import draw_episode
from lerobot_lang.augment.compositing import (
    composite,
    prepare_pastes,
    transformed_sprite,
)
from lerobot_lang.augment.sprites import load_sprite_folder

ASOR_GRID = Path(__file__).resolve().parents[2] / "shared" / "fixtures" / "asor_objects_grid"  # ../shared of the repo
SIDE = 128
MAX_DIFFERENCE = 2  # grey levels allowed between the batched and the PIL streams


def batched_streams(demo, empty, library, draw, frame_hw, out):
    """What the converter runs per episode (``asor.episode_streams`` less O_E, a plain copy): the
    sprites prepared once, three batched blends into the output buffers."""
    clutter = prepare_pastes(library, draw.distractor_placements, frame_hw)
    target = prepare_pastes(library, draw.target_placement, frame_hw)
    return composite(demo, clutter, out[0]), composite(empty, target, out[1]), composite(empty, clutter + target, out[2])


def pil_streams(demo, empty, library, draw, frame_hw, out):
    """The straightforward way: PIL ``paste`` with the sprite's alpha as mask, per sprite per frame
    (sprites prepared once per episode, as in the batched path)."""
    def prepared(placements):
        out = []
        for p in placements:
            rgba, x, y = transformed_sprite(library.objects[p.object_index].cells[p.cell], p, frame_hw)
            out.append((Image.fromarray(rgba, "RGBA"), x, y))
        return out

    clutter, target = prepared(draw.distractor_placements), prepared(draw.target_placement)
    for t in range(len(demo)):
        for stream, frame, sprites in ((0, demo[t], clutter), (1, empty[t], target), (2, empty[t], clutter + target)):
            image = Image.fromarray(frame)
            for sprite, x, y in sprites:
                image.paste(sprite, (x, y), sprite)
            out[stream][t] = np.asarray(image)
    return out


def copy_streams(demo, empty, library, draw, frame_hw, out):
    """The floor: the three output streams copied from their sources with no sprite at all."""
    for buffer, source in zip(out, (demo, empty, empty), strict=True):
        np.copyto(buffer, source)
    return out


def time_method(method, episodes, library, frame_hw) -> tuple[float, list]:
    """Seconds for all episodes; each method writes into preallocated (T, H, W, 3) buffers, as the converter does."""
    outputs = [tuple(np.empty_like(demo) for _ in range(3)) for demo, _, _ in episodes]
    for buffers in outputs:
        for buffer in buffers:
            buffer.fill(0)  # touch the pages before timing
    started = time.perf_counter()
    for (demo, empty, draw), buffers in zip(episodes, outputs, strict=True):
        method(demo, empty, library, draw, frame_hw, buffers)
    return time.perf_counter() - started, outputs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--frames", type=int, default=100, help="frames per episode")
    parser.add_argument("--repeats", type=int, default=3, help="best of N timings")
    args = parser.parse_args()
    torch.set_num_threads(1)
    cv2.setNumThreads(1)
    frame_hw = (SIDE, SIDE)
    library = load_sprite_folder(ASOR_GRID, frame_hw)
    rng = np.random.default_rng(0)
    episodes = [(rng.integers(0, 256, (args.frames, SIDE, SIDE, 3), dtype=np.uint8),
                 rng.integers(0, 256, (args.frames, SIDE, SIDE, 3), dtype=np.uint8),
                 draw_episode(np.random.default_rng(e), library, None)) for e in range(args.episodes)]
    frames = args.episodes * args.frames
    methods = {"batched": batched_streams, "pil": pil_streams, "copy": copy_streams}
    runs = {name: [] for name in methods}
    for _ in range(args.repeats):  # interleaved, so a change of load hits every method alike
        for name, method in methods.items():
            runs[name].append(time_method(method, episodes, library, frame_hw))
    timings = {name: min(seconds for seconds, _ in timed) for name, timed in runs.items()}
    ours, pils = runs["batched"][0][1], runs["pil"][0][1]
    deterministic = all(np.array_equal(a, b) for _, other in runs["batched"][1:]
                        for buffers, again in zip(ours, other, strict=True) for a, b in zip(buffers, again, strict=True))
    differences = [np.abs(a.astype(np.int16) - b) for buffers, references in zip(ours, pils, strict=True)
                   for a, b in zip(buffers, references, strict=True)]
    worst = max(int(d.max()) for d in differences)
    differing = sum(int(np.count_nonzero(d)) for d in differences) / sum(d.size for d in differences)
    pasted = sum(int(np.count_nonzero(a != b)) for buffers, (demo, empty, _) in zip(ours, episodes, strict=True)
                 for a, b in zip(buffers, (demo, empty, empty), strict=True)) / (3 * frames * SIDE * SIDE * 3)
    print(f"{args.episodes} episodes x {args.frames} frames at {SIDE}x{SIDE}, 3 composited streams per frame, "
          f"1 thread, best of {args.repeats}")
    for name, seconds in timings.items():
        print(f"  {name:8s} {frames / seconds:10.0f} frames/s  ({seconds:.3f} s)")
    print(f"  speed-up {timings['pil'] / timings['batched']:.1f}x; max |batched - PIL| pixel difference {worst} "
          f"({100 * differing:.2f} % of values differ); {100 * pasted:.1f} % of values changed by the sprites; "
          f"batched repeats identical: {deterministic}")
    if worst > MAX_DIFFERENCE or not deterministic:
        raise SystemExit(f"batched output disagrees with PIL by {worst} > {MAX_DIFFERENCE} grey levels "
                         f"or is not deterministic")

if __name__ == "__main__":
    main()
