"""``--dataset.video_backend=frame_cache``: decoded frames cached on disk, the pixels lerobot's decoder returns."""

from __future__ import annotations

import json

import pytest
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.datasets.video_utils import FrameTimestampError

from dataset_builders.sim import build_sim
from lerobot_lang import frame_cache

CAMERA = "observation.images.top"


@pytest.fixture(scope="module")
def video_build(tmp_path_factory):
    return build_sim("pick", 2, 0, tmp_path_factory.mktemp("ds") / "pick", camera_size=(32, 32)).out


def test_the_frame_cache_returns_the_same_pixels_as_lerobots_decoder(video_build, tmp_path, monkeypatch):
    monkeypatch.setenv(frame_cache.ENV_VAR, str(tmp_path / "cache"))
    frame_cache.install()
    decoded = LeRobotDataset("local/pick", root=video_build, video_backend="pyav")
    cached = LeRobotDataset("local/pick", root=video_build, video_backend=frame_cache.BACKEND)
    assert len(decoded) == len(cached) > 50
    for i in range(len(decoded)):  # every frame, both episodes
        a, b = decoded[i], cached[i]
        assert torch.equal(a[CAMERA], b[CAMERA]), i
        assert torch.equal(a["observation.state"], b["observation.state"])
    entries = [p for p in (tmp_path / "cache").iterdir() if not p.name.startswith(".")]
    videos = list(video_build.glob("videos/**/*.mp4"))
    assert sorted(e.name for e in entries) == sorted({frame_cache.video_key(v) for v in videos})
    meta = json.loads((entries[0] / "meta.json").read_text())
    assert meta["shape"][0] == len(decoded) and meta["shape"][1:] == [32, 32, 3]


def test_a_cached_video_is_keyed_by_its_bytes_and_read_from_disk_afterwards(video_build, tmp_path, monkeypatch):
    monkeypatch.setenv(frame_cache.ENV_VAR, str(tmp_path / "cache"))
    video = next(video_build.glob("videos/**/*.mp4"))
    copy = tmp_path / "copy.mp4"
    copy.write_bytes(video.read_bytes())
    first = frame_cache.read_frames(video, [0.0, 0.1], tolerance_s=1e-4, return_uint8=True)
    assert first.dtype == torch.uint8 and first.shape == (2, 3, 32, 32)
    assert len(list((tmp_path / "cache").iterdir())) == 1  # the copy shares the entry
    assert torch.equal(frame_cache.read_frames(copy, [0.0, 0.1], tolerance_s=1e-4, return_uint8=True), first)
    edited = tmp_path / "edited.mp4"
    edited.write_bytes(video.read_bytes() + b"\0")
    assert frame_cache.video_key(edited) != frame_cache.video_key(video)


def test_a_timestamp_without_a_frame_is_refused_as_lerobot_refuses_it(video_build, tmp_path, monkeypatch):
    monkeypatch.setenv(frame_cache.ENV_VAR, str(tmp_path / "cache"))
    video = next(video_build.glob("videos/**/*.mp4"))
    with pytest.raises(FrameTimestampError, match="no frame within"):
        frame_cache.read_frames(video, [1e4], tolerance_s=1e-4)


def test_a_video_that_cannot_be_decoded_leaves_no_cache_entry(tmp_path, monkeypatch):
    monkeypatch.setenv(frame_cache.ENV_VAR, str(tmp_path / "cache"))
    broken = tmp_path / "broken.mp4"
    broken.write_bytes(b"not a video")
    with pytest.raises(Exception):  # noqa: B017  pyav's own error type for an unreadable container
        frame_cache.read_frames(broken, [0.0], tolerance_s=1e-4)
    assert list((tmp_path / "cache").iterdir()) == []


def test_other_backends_still_reach_lerobots_decoder():
    from lerobot.datasets import dataset_reader

    frame_cache.install()
    frame_cache.install()  # idempotent: one wrapper
    with pytest.raises(ValueError, match="Unsupported video backend"):
        dataset_reader.decode_video_frames("x.mp4", [0.0], 1e-4, "no_such_backend")
