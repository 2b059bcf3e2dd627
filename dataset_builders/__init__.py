"""Dataset builders: one module per source format, all writing through :mod:`dataset_builders.writer`."""

IMAGE_STORAGES = ("video", "png")
"""How the builders store camera frames: ``video`` (lerobot's default: AV1/H.264 files, small, about 6 ms
to decode one random 128² frame here) or ``png`` (lerobot's native ``image`` feature: lossless PNGs in
the data parquet, several times larger on disk, a fraction of a millisecond to decode)."""

FLOAT32_MAX = 3.4028234663852886e38
"""The largest finite float32: the builders store state, action and detections as float32, so a raw
value beyond it (say 1e308) would silently become inf; the raw readers refuse it at input instead."""


def first_row_beyond_float32(array) -> int | None:
    """The first row (axis 0) of a finite numeric ``array`` holding a value float32 cannot represent, or None."""
    import numpy as np

    bad = np.abs(np.asarray(array, dtype=np.float64)) > FLOAT32_MAX
    return int(np.argwhere(bad)[0][0]) if bad.any() else None
