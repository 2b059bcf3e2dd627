"""``lerobot-lang build sim --image-storage png``: camera frames as lerobot's own lossless ``image`` feature."""

from __future__ import annotations

import json

import numpy as np
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from dataset_builders.sim import BuildInputError, build_sim, expert_seed
from lerobot_lang.cli import main
from lerobot_lang.envs.rollout import collect_episode
from lerobot_lang.sidecar import read_build, read_episode_entries


def test_png_storage_returns_the_rendered_pixels_exactly_and_the_video_build_within_codec_error(tmp_path):
    png = build_sim("pick", 1, 0, tmp_path / "png", camera_size=(32, 32), image_storage="png").out
    video = build_sim("pick", 1, 0, tmp_path / "video", camera_size=(32, 32)).out
    assert json.loads((png / "meta" / "info.json").read_text())["features"]["observation.images.top"]["dtype"] == "image"
    assert not (png / "videos").exists() and read_build(png)["image_storage"] == "png"
    assert "--image-storage png" in read_build(png)["command"]
    info = read_episode_entries(png)[0]["info"]
    seed = info["expert_seed"]
    assert seed == expert_seed(0, 0, info["expert_attempts"] - 1)
    rendered = collect_episode("pick", seed, camera_size=(32, 32)).frames["observation.images.top"]
    a = LeRobotDataset("local/png", root=png, video_backend="pyav")
    b = LeRobotDataset("local/video", root=video, video_backend="pyav")
    assert len(a) == len(b) == len(rendered)
    for i in (0, len(a) // 2, len(a) - 1):
        stored = (a[i]["observation.images.top"].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)
        np.testing.assert_array_equal(stored, rendered[i])  # lossless: the env's own pixels
        decoded = b[i]["observation.images.top"].numpy() * 255
        assert np.abs(decoded - a[i]["observation.images.top"].numpy() * 255).mean() < 12  # lossy codec, same frame
    assert main(["check", "--root", str(png)]) == 0


def test_bad_image_storage_is_refused_before_anything_is_written(tmp_path):
    with pytest.raises(BuildInputError, match="image_storage must be one of video, png"):
        build_sim("pick", 1, 0, tmp_path / "ds", image_storage="jpeg")
    assert not (tmp_path / "ds").exists()
