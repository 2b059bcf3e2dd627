"""A decoded-frame cache for video datasets, under unmodified ``lerobot-train``.

lerobot decodes every sampled frame from its video file with pyav: seek to the key frame before it,
decode forward. On a 128² AV1 sim dataset that is about 6 ms a sample on one core (issue 15), which
caps any image policy near 160 samples/s before its own compute. Select this cache as the video
backend instead::

    lerobot-train ... --dataset.video_backend=frame_cache

The first read of a video file decodes the whole file once, with the calls lerobot's pyav backend
makes (``to_ndarray(format="rgb24")``), into a uint8 ``(frames, H, W, 3)`` file on disk; every
sample after that is a memory-mapped read. Timestamps are matched as lerobot's pyav backend matches
them: the nearest decoded frame, which must lie within ``tolerance_s`` (else ``FrameTimestampError``).
So the cache returns the pixels lerobot's decoder returns (``tests/test_frame_cache.py``).

* **Key**: the SHA-256 of the video file's bytes (and :data:`FORMAT`), so an edited or re-encoded
  video gets a new entry, and copies of a dataset share one.
* **Where**: ``$LEROBOT_LANG_FRAME_CACHE``, else ``$XDG_CACHE_HOME/lerobot-lang/frames``, else
  ``~/.cache/lerobot-lang/frames``. An entry is written to a temporary folder and renamed into place,
  so a killed decode leaves no half entry; delete the folder to free the space.
* **Size**: the decoded frames, ``frames × H × W × 3`` bytes (20 k frames of 128² are 0.98 GB).

Depth videos, and every other backend name, go to lerobot's own decoder unchanged. :func:`install`
(run when lerobot imports our plugin) puts :func:`decode_video_frames` in front of the one lerobot's
dataset reader calls, and :mod:`lerobot_lang.delta_rows`' one-read delta windows in front of its
column reads. A reader of this backend holds the name as :class:`BackendName`, so that a DataLoader
worker started with ``spawn`` (lerobot-train's default, a fresh interpreter without our plugin)
installs both when it unpickles the dataset.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import tempfile
from pathlib import Path

import av
import numpy as np
import torch

BACKEND = "frame_cache"
FORMAT = "lerobot_lang frame cache v1 (rgb24 uint8, pyav)"
ENV_VAR = "LEROBOT_LANG_FRAME_CACHE"
_FRAMES, _META = "frames.u8", "meta.json"
_log = logging.getLogger(__name__)
_open: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}  # (cache dir's env, path, inode, size, mtime) -> frames, times


def cache_dir() -> Path:
    """Where the decoded frames live (module doc)."""
    if os.environ.get(ENV_VAR):
        return Path(os.environ[ENV_VAR])
    base = Path(os.environ["XDG_CACHE_HOME"]) if os.environ.get("XDG_CACHE_HOME") else Path.home() / ".cache"
    return base / "lerobot-lang" / "frames"


def video_key(video_path: Path) -> str:
    """The cache key of a video file: SHA-256 of the cache format and the file's bytes."""
    digest = hashlib.sha256(FORMAT.encode())
    with open(video_path, "rb") as f:
        for block in iter(lambda: f.read(1 << 22), b""):
            digest.update(block)
    return digest.hexdigest()


def cached_frames(video_path: Path | str) -> tuple[np.ndarray, np.ndarray]:
    """``(frames (n, H, W, 3) uint8 memmap, times (n,) seconds)`` of a video, decoding it on first use."""
    stat = os.stat(video_path)  # one system call a sample: an edited file gets a new handle
    handle = (os.environ.get(ENV_VAR), os.environ.get("XDG_CACHE_HOME"), str(video_path), stat.st_ino, stat.st_size,
              stat.st_mtime_ns)
    if handle not in _open:
        video_path = Path(video_path)
        entry = cache_dir() / video_key(video_path)
        if not (entry / _META).is_file():
            _decode_into(video_path, entry)
        meta = json.loads((entry / _META).read_text())
        frames = np.memmap(entry / _FRAMES, dtype=np.uint8, mode="r", shape=tuple(meta["shape"]))
        _open[handle] = frames, np.asarray(meta["times"], dtype=np.float64)
    return _open[handle]


def _decode_into(video_path: Path, entry: Path) -> None:
    """Decode every frame of ``video_path`` into the cache entry ``entry``, atomically."""
    entry.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{entry.name}.", dir=entry.parent))
    try:
        times, shape = [], None
        with av.open(str(video_path)) as container, open(tmp / _FRAMES, "wb") as out:
            stream = container.streams.video[0]
            _log.info("frame cache: decoding %s once (%s frames) into %s", video_path, stream.frames or "?", entry)
            for frame in container.decode(stream):
                if frame.pts is None:
                    continue
                pixels = frame.to_ndarray(format="rgb24")
                if shape is not None and pixels.shape != shape:
                    raise ValueError(f"{video_path}: frame at pts {frame.pts} is {pixels.shape}, earlier ones {shape}")
                shape = pixels.shape
                out.write(np.ascontiguousarray(pixels).tobytes())
                times.append(float(frame.pts * stream.time_base))
        if shape is None:
            raise ValueError(f"{video_path}: no video frame could be decoded")
        (tmp / _META).write_text(json.dumps({"format": FORMAT, "video": str(video_path),
                                             "shape": [len(times), *shape], "times": times}))
        try:
            tmp.rename(entry)
        except OSError:  # another process cached the same video first: keep its entry
            if not (entry / _META).is_file():
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def read_frames(video_path: Path | str, timestamps: list[float], tolerance_s: float,
                return_uint8: bool = False) -> torch.Tensor:
    """The frames nearest ``timestamps`` as lerobot's pyav backend returns them: (n, 3, H, W), uint8
    with ``return_uint8``, else float32 in [0, 1]."""
    from lerobot.datasets.video_utils import FrameTimestampError

    frames, times = cached_frames(video_path)
    query = np.asarray(timestamps, dtype=np.float64)
    right = np.clip(np.searchsorted(times, query), 1, len(times) - 1) if len(times) > 1 else np.zeros(len(query), int)
    left = np.maximum(right - 1, 0)
    nearest = np.where(np.abs(times[left] - query) <= np.abs(times[right] - query), left, right)
    gap = np.abs(times[nearest] - query)
    if not (gap < tolerance_s).all():
        raise FrameTimestampError(f"{video_path}: timestamps {query[gap >= tolerance_s].tolist()} have no frame within "
                                  f"{tolerance_s=} (frame cache, backend {BACKEND!r})")
    out = torch.from_numpy(np.ascontiguousarray(frames[nearest])).permute(0, 3, 1, 2)
    return out if return_uint8 else out.float() / 255


class BackendName(str):
    """``"frame_cache"`` as a dataset reader holds it: unpickling it (in a spawned loader process) installs the backend."""

    def __reduce__(self):
        return _installed_name, (str(self),)


def _installed_name(name: str) -> BackendName:
    install()
    return BackendName(name)


def install() -> None:
    """Make ``--dataset.video_backend=frame_cache`` reach :func:`read_frames` and the one-read delta windows
    in lerobot's dataset reader, in this process and in the loader processes it spawns."""
    from lerobot.datasets import dataset_reader

    from lerobot_lang import delta_rows

    delta_rows.install(BACKEND)
    lerobot_decode = dataset_reader.decode_video_frames
    if getattr(lerobot_decode, "frame_cache", False):
        return
    lerobot_init = dataset_reader.DatasetReader.__init__

    def __init__(self, *args, **kwargs):
        lerobot_init(self, *args, **kwargs)
        if self._video_backend == BACKEND:
            self._video_backend = BackendName(BACKEND)

    dataset_reader.DatasetReader.__init__ = __init__

    def decode_video_frames(video_path, timestamps, tolerance_s, backend=None, return_uint8=False, is_depth=False):
        if backend == BACKEND and not is_depth:
            return read_frames(video_path, timestamps, tolerance_s, return_uint8)
        return lerobot_decode(video_path, timestamps, tolerance_s, "pyav" if backend == BACKEND else backend,
                              return_uint8=return_uint8, is_depth=is_depth)

    decode_video_frames.frame_cache = True
    decode_video_frames.__doc__ = f"lerobot's decode_video_frames, plus backend {BACKEND!r} (lerobot_lang.frame_cache)"
    dataset_reader.decode_video_frames = decode_video_frames
