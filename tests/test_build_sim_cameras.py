"""``lerobot-lang build sim --cameras``: a dataset without any camera (LanguagePolicies reads none)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from conftest import fake_episode, run_cli
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from dataset_builders.sim import build_sim
from lerobot_lang.sidecar import read_build, read_episode_entries

SAME_COLUMNS = ("observation.state", "action", "observation.objects", "task_index", "timestamp", "frame_index")


def frames(root: Path):
    return pq.read_table(sorted((root / "data").rglob("*.parquet"))).to_pandas()


def test_cameras_none_has_no_image_feature_and_the_same_frames_as_a_camera_build(tmp_path, capsys):
    roots = {}
    for name, cameras in (("none", ()), ("top", ("top",))):
        roots[name] = build_sim("pick", 2, 0, tmp_path / name, camera_size=(32, 32), cameras=cameras).out
    none, top = roots["none"], roots["top"]
    features = json.loads((none / "meta" / "info.json").read_text())["features"]
    assert not [key for key in features if key.startswith("observation.images")] and not (none / "videos").exists()
    assert "observation.images.top" in json.loads((top / "meta" / "info.json").read_text())["features"]
    a, b = frames(none), frames(top)
    for column in SAME_COLUMNS:  # the detections of a camera-less build equal the camera build's
        np.testing.assert_array_equal(np.stack(a[column].to_numpy()), np.stack(b[column].to_numpy()), err_msg=column)
    assert a["language_persistent"].astype(str).equals(b["language_persistent"].astype(str))
    strip = [{k: v for k, v in entry.items() if k != "uid"} for entry in read_episode_entries(none)]
    assert strip == [{k: v for k, v in entry.items() if k != "uid"} for entry in read_episode_entries(top)]
    assert read_build(none)["cameras"] == [] and read_build(top)["cameras"] == ["top"]
    assert "--cameras none" in read_build(none)["command"]
    code, out, err = run_cli(["check", "--root", none], capsys)
    assert code == 0, out + err


def test_a_camera_less_fake_build_loads_in_lerobot(tmp_path):
    out = build_sim("push", 2, 0, tmp_path / "ds", camera_size=(16, 16), cameras=(), episode_source=fake_episode).out
    sample = LeRobotDataset("local/ds", root=out, video_backend="pyav")[0]
    assert "observation.state" in sample and not [key for key in sample if key.startswith("observation.images")]


def test_cameras_flag_help_and_bad_names(tmp_path, capsys):
    code, out, _ = run_cli(["build", "sim", "--help"], capsys)
    assert code == 0 and "--cameras none records no camera at all" in out
    argv = ["build", "sim", "--task", "pick", "--episodes", "1", "--out", tmp_path / "ds", "--cameras", "top,side"]
    code, _, err = run_cli(argv, capsys)
    assert code == 2 and "cameras must be distinct names from top, front" in err and err.strip().count("\n") == 0
    assert not (tmp_path / "ds").exists()
