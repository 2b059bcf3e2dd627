"""The timing loop shared by merge_time.py and augment_copy_time.py: one run with our skip of
lerobot's no-op image-embedding pass, one with lerobot's pass as it is."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from pathlib import Path


def time_with_and_without_the_skip(run: Callable[[Path], object], module, out: Path) -> dict[str, float]:
    """Seconds of ``run(out / "ours")`` and then ``run(out / "lerobots")`` with ``module``'s
    ``skip_no_op_image_embedding`` replaced by a no-op context (lerobot's embedding pass runs)."""
    seconds = {}
    for name in ("ours", "lerobots"):
        if name == "lerobots":
            module.skip_no_op_image_embedding = contextlib.nullcontext  # lerobot's pass as it is
        start = time.perf_counter()
        run(out / name)
        seconds[name] = time.perf_counter() - start
        print(f"{name}: {seconds[name]:.1f} s", flush=True)
    return seconds
