"""``lerobot-lang build asor``: a raw ASOR tree made here (ASOR's own layout) -> a LeRobot dataset."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from conftest import run_cli
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from dataset_builders.asor import STATE_ORDER, match_images
from lerobot_lang.cli import main
from lerobot_lang.sidecar import read_build, read_episode_entries

BIN = Path(sys.executable).parent
IMAGE_HW = (32, 48)  # AV1 needs >= 32 px of height
CAMERAS = (1, 2)
STEP_MS = 100
ANNOTATIONS = {
    5001: [("pick-up white towel", ["1", "2"]), ("pick-up red bowl", ["4"])],
    5002: [("push blue box from left to right", ["3"])],
}
FRAMES = {"1": 8, "2": 6, "3": 7, "4": 5}


def frame_color(task: int, dem: str, camera: int, row: int) -> tuple[int, int, int]:
    """A flat BGR colour per image, so decoded frames can be told apart."""
    return (20 * row % 256, (40 * camera + int(dem) * 30) % 256, (task - 5000) * 90 % 256)


def make_asor_tree(root: Path, annotations=ANNOTATIONS, frames=FRAMES, cameras=CAMERAS) -> Path:
    """ASOR's layout: <task>_task_annotation.csv, <task>/<dem>-joints.npy, <task>/<dem>/{robot,human}/camera-N/<t>.jpg.

    Joint rows are STEP_MS apart; image timestamps jitter by up to 20 ms. Every demo's last row has
    no camera-2 image (the row must be dropped) and camera 1 has one extra image between rows (unused).
    """
    root.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    for task, rows in annotations.items():
        lines = [",".join([sentence, *dems]) for sentence, dems in rows]
        (root / f"{task}_task_annotation.csv").write_text("\n".join(lines) + "\n")
        for _, dems in rows:
            for dem in dems:
                write_demo(root, task, dem, frames[dem], cameras, rng)
    return root


def write_demo(root: Path, task: int, dem: str, n: int, cameras, rng) -> np.ndarray:
    stamps = 1_000_000 + STEP_MS * np.arange(n)
    commands = rng.uniform(-1, 1, (n, 7)).round(4)
    joints = np.column_stack([stamps, np.full(n, task), np.full(n, 7), commands])
    (root / str(task)).mkdir(exist_ok=True)
    np.save(root / str(task) / f"{dem}-joints.npy", joints)
    for camera in cameras:
        folder = root / str(task) / dem / "robot" / f"camera-{camera}"
        folder.mkdir(parents=True)
        for row in range(n - 1 if camera == 2 else n):
            jitter = int(rng.integers(-20, 21))
            image = np.full((*IMAGE_HW, 3), frame_color(task, dem, camera, row), dtype=np.uint8)
            cv2.imwrite(str(folder / f"{stamps[row] + jitter}.jpg"), image)
        if camera == 1:
            cv2.imwrite(str(folder / f"{stamps[0] + STEP_MS // 2}.jpg"), np.zeros((*IMAGE_HW, 3), np.uint8))
        human = root / str(task) / dem / "human" / f"camera-{camera}"
        human.mkdir(parents=True)
        cv2.imwrite(str(human / f"{stamps[0]}.jpg"), np.zeros((*IMAGE_HW, 3), np.uint8))
    return joints


def data_files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted((root / "data").rglob("*.parquet"))}


@pytest.fixture(scope="module")
def asor_src(tmp_path_factory) -> Path:
    return make_asor_tree(tmp_path_factory.mktemp("asor") / "raw")


@pytest.fixture(scope="module")
def built(asor_src, tmp_path_factory):
    out = tmp_path_factory.mktemp("asor_out") / "ds"
    code = main(["build", "asor", "--src", str(asor_src), "--out", str(out)])
    assert code == 0
    return out


def expected_episodes():
    return [(task, dem, sentence) for task, rows in ANNOTATIONS.items() for sentence, dems in rows for dem in dems]


def test_episodes_cameras_and_tasks(built):
    dataset = LeRobotDataset("local/ds", root=built, video_backend="pyav")
    assert dataset.num_episodes == 4
    assert dataset.meta.video_keys == ["observation.images.camera_1", "observation.images.camera_2"]
    assert dataset.meta.features["observation.images.camera_1"]["shape"] == (*IMAGE_HW, 3)
    entries = read_episode_entries(built)
    assert [(e["info"]["asor_task"], e["info"]["demo"], e["task"]) for e in entries] == expected_episodes()
    assert entries[3]["spec"]["action"] == "push" and entries[3]["spec"]["target"] == {"kind": "box", "color": "blue"}
    assert read_build(built)["cameras"] == [1, 2]


def test_state_and_action_come_from_the_npy(built, asor_src):
    dataset = LeRobotDataset("local/ds", root=built, video_backend="pyav")
    for episode, (task, dem, _) in enumerate(expected_episodes()):
        joints = np.load(asor_src / str(task) / f"{dem}-joints.npy")[:-1]  # the last row has no camera-2 image
        commands = joints[:, STATE_ORDER].astype(np.float32)
        frames = dataset.hf_dataset.filter(lambda e, i=episode: e["episode_index"] == i)
        state = np.stack([np.asarray(s) for s in frames["observation.state"]])
        action = np.stack([np.asarray(a) for a in frames["action"]])
        np.testing.assert_array_equal(state, commands)
        np.testing.assert_array_equal(action, np.concatenate([commands[1:], commands[-1:]]))
        entry = read_episode_entries(built)[episode]
        assert entry["info"]["dropped_rows"] == 1 and entry["info"]["timestamps"] == joints[:, 0].tolist()
        assert entry["info"]["unused_images"] == 2  # camera 1's extra image and its image of the dropped row


def test_decoded_frames_match_the_jpgs(built):
    dataset = LeRobotDataset("local/ds", root=built, video_backend="pyav")
    frame = dataset[2]  # episode 0, row 2
    for camera in CAMERAS:
        image = (frame[f"observation.images.camera_{camera}"].permute(1, 2, 0).numpy() * 255).round()
        expected = np.array(frame_color(5001, "1", camera, 2)[::-1], dtype=np.float64)  # BGR -> RGB
        assert np.abs(image.reshape(-1, 3).mean(axis=0) - expected).max() < 12


def test_summary_counts_dropped_rows_and_unused_images(asor_src, tmp_path, capsys):
    code, out, _ = run_cli(["build", "asor", "--src", asor_src, "--out", tmp_path / "ds"], capsys)
    assert code == 0
    assert "wrote 4 ASOR episodes (22 frames, cameras camera_1, camera_2)" in out
    assert "dropped 4 joint rows without an image in every camera, ignored 8 unmatched images" in out


@pytest.mark.parametrize("scale", [[], ["--workers", "2"]], ids=["in-process", "datatrove-2-workers"])
def test_same_tree_gives_identical_parquet(built, asor_src, tmp_path, scale):
    again = tmp_path / "again"
    assert main(["build", "asor", "--src", str(asor_src), "--out", str(again), *scale]) == 0
    assert data_files(again) == data_files(built)
    assert read_episode_entries(again) == read_episode_entries(built)


def test_lerobot_edit_dataset_info_reads_it(built):
    info = subprocess.run([BIN / "lerobot-edit-dataset", "--repo_id", "local/ds", "--root", built,
                           "--operation.type", "info"], capture_output=True, text=True, timeout=120, check=False)  # fmt: skip
    assert info.returncode == 0, info.stderr[-2000:]


def test_match_images_takes_the_nearest_within_tolerance():
    images = {100.0: Path("a"), 205.0: Path("b"), 300.0: Path("c")}
    files = match_images(np.array([90.0, 150.0, 200.0, 260.0, 400.0]), images, tolerance=50)
    assert files.tolist() == ["a", "a", "b", "c", ""]  # 400 is 100 from c: over the tolerance
    assert match_images(np.array([1.0]), {}, 5).tolist() == [""]
