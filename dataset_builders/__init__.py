"""Dataset builders: one module per source format, all writing through :mod:`dataset_builders.writer`."""

IMAGE_STORAGES = ("video", "png")
"""How the builders store camera frames: ``video`` (lerobot's default: AV1/H.264 files, small, about 6 ms
to decode one random 128² frame here) or ``png`` (lerobot's native ``image`` feature: lossless PNGs in
the data parquet, several times larger on disk, a fraction of a millisecond to decode)."""
