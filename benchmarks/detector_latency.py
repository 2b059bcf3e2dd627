"""Milliseconds per frame on one core: our heat-map detector against torchvision's small detection
models, untrained (latency does not depend on the weights), on one 128² frame (issue 18: "choose the
architecture by measurement"; the goal is <= 20 ms a 128² image).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/detector_latency.py [--size 128] [--repeats 20]

torchvision's models are built with ``weights=None, weights_backbone=None`` (no download) and their
own transform resizing the frame to their ``min_size``; ours reads the frame at its own size.
Prints the median of ``--repeats`` calls after 3 warm-up calls.
"""

from __future__ import annotations

import argparse
import time

import torch


def median_ms(fn, repeats: int) -> float:
    for _ in range(3):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return sorted(times)[len(times) // 2] * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--size", type=int, default=128)
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    from torchvision.models import detection

    from lerobot_lang.detect.model import DetectorConfig, HeatmapDetector

    torch.set_num_threads(1)
    frame = torch.rand(1, 3, args.size, args.size)
    ours = HeatmapDetector(DetectorConfig(image_size=(args.size, args.size))).eval()
    rows = [("ours: heat-map detector (lerobot_lang.detect)", lambda: ours.detect(frame))]
    for name, kwargs in (("fasterrcnn_mobilenet_v3_large_320_fpn", {}), ("ssdlite320_mobilenet_v3_large", {}),
                         ("fcos_resnet50_fpn", {"min_size": 320, "max_size": 320})):
        model = getattr(detection, name)(weights=None, weights_backbone=None, num_classes=25, **kwargs).eval()
        rows.append((f"torchvision {name}", lambda model=model: model([frame[0]])))
    print(f"| detector (untrained, one core, {args.size}² frame) | ms a frame (median of {args.repeats}) |\n|---|---:|")
    with torch.no_grad():
        for name, fn in rows:
            print(f"| {name} | {median_ms(fn, args.repeats):.1f} |", flush=True)


if __name__ == "__main__":
    main()
