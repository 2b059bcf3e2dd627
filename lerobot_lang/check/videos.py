"""``videos``: each camera of each episode decodes (lerobot's ``decode_video_frames``, backend pyav) at
its first, middle and last frame, within lerobot's default timestamp tolerance, and with the shape of
``info.json``. Decoding seeks to 3 frames per episode and camera (a tqdm bar counts them).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from lerobot_lang.check import lerobot_compat
from lerobot_lang.check.data import Dataset
from lerobot_lang.check.report import ERROR, Collector


def check(ds: Dataset, out: Collector) -> None:
    """Decode the first, middle and last frame of every episode and camera with lerobot's pyav decoder."""
    from tqdm import tqdm

    cameras = [k for k, spec in ds.info.features.items() if spec["dtype"] == "video"]
    if not cameras:
        return
    jobs = [(i, camera) for i in range(len(ds.meta["episode_index"])) for camera in cameras]
    with _one_torch_thread():
        for i, camera in tqdm(jobs, desc="decoding videos", unit="video", disable=not ds.progress, leave=False):
            _check_episode_video(ds, i, camera, out)


@contextlib.contextmanager
def _one_torch_thread() -> Iterator[None]:
    """decode_video_frames makes tiny torch tensors; torch's thread pool made each call 5x slower here.

    (2-core CPU, 94k-frame AV1 file: 0.10 s -> 0.019 s per call, mostly in ``Tensor.contiguous``.)
    """
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def _check_episode_video(ds: Dataset, i: int, camera: str, out: Collector) -> None:
    """Decode one episode's first, middle and last frame of ``camera``."""
    info, meta = ds.info, ds.meta
    episode, length = meta["episode_index"][i], meta["length"][i]
    columns = [f"videos/{camera}/{name}" for name in ("chunk_index", "file_index", "from_timestamp")]
    if any(c not in meta for c in columns):
        out.add("videos", ERROR, meta["_file"][i], f"videos/{camera}/*", "missing video location columns",
                episode=episode, kind="columns")
        return
    chunk, file_index, from_ts = (meta[c][i] for c in columns)
    relpath = lerobot_compat.video_relpath(info, camera, chunk, file_index)
    if not (ds.root / relpath).is_file():
        out.add("videos", ERROR, relpath, camera, "video file missing", episode=episode, kind="missing")
        return
    height, width, channels = info.features[camera]["shape"]
    for frame in sorted({0, length // 2, max(length - 1, 0)}):
        timestamp = from_ts + frame / info.fps
        try:  # one call per frame: each seeks to its own keyframe (one call for all would decode the episode)
            decoded = lerobot_compat.decode_frame(ds.root / relpath, timestamp)
        except Exception as error:  # noqa: BLE001 - PyAV/FFmpeg raise many types; all mean "does not decode"
            message = str(error).splitlines()[0] if str(error) else type(error).__name__
            out.add("videos", ERROR, relpath, camera, f"frame {frame} (t={timestamp:.4f}s) does not decode: "
                    f"{type(error).__name__}: {message}", episode=episode, kind="decode")
            return
        if tuple(decoded.shape[1:]) != (channels, height, width):
            out.add("videos", ERROR, relpath, camera, f"decodes to {tuple(decoded.shape[1:])} (C, H, W), "
                    f"meta/info.json says {(channels, height, width)}", episode=episode, kind="shape")
            return
