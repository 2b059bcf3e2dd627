"""``lerobot-lang build languagepolicies`` on LP's real sample pair (read from ../shared/fixtures, never copied)."""

from __future__ import annotations

import json
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from conftest import run_cli
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from dataset_builders.languagepolicies import STATE_COLUMNS
from lerobot_lang.cli import main
from lerobot_lang.sidecar import read_build, read_episode_entries

SAMPLE = Path("/work/shared/fixtures/languagepolicies_sample")
PAIR = ("0grm2RA9ZnK_1.json", "0grm2RA9ZnK_2.json")
BIN = Path(sys.executable).parent

pytestmark = pytest.mark.skipif(not SAMPLE.is_dir(), reason=f"LP sample fixture missing: {SAMPLE}")


def data_files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted((root / "data").rglob("*.parquet"))}


def episode_files(root: Path) -> dict[str, bytes]:
    folder = root / "meta/lerobot_lang/episode_files"
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def raw() -> list[dict]:
    return [json.loads((SAMPLE / name).read_text()) for name in PAIR]


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("lp") / "ds"
    assert main(["build", "languagepolicies", "--src", str(SAMPLE), "--out", str(out)]) == 0
    return out


def episode_frames(dataset: LeRobotDataset, episode: int, key: str) -> np.ndarray:
    frames = dataset.hf_dataset.filter(lambda e: e["episode_index"] == episode)
    return np.stack([np.asarray(v) for v in frames[key]])


def test_two_episodes_whose_state_action_and_task_match_the_json(built, raw):
    dataset = LeRobotDataset("local/ds", root=built, video_backend="pyav")
    assert dataset.num_episodes == 2 and dataset.meta.fps == 20
    assert dataset.meta.video_keys == []  # the one image per sub-task is not a per-frame video
    for episode, data in enumerate(raw):
        state = np.asarray(data["state/raw"], dtype=np.float64)[:, STATE_COLUMNS].astype(np.float32)
        np.testing.assert_array_equal(episode_frames(dataset, episode, "observation.state"), state)
        np.testing.assert_array_equal(episode_frames(dataset, episode, "action"), np.concatenate([state[1:], state[-1:]]))
    tasks = [dataset[int(i)]["task"] for i in dataset.meta.episodes["dataset_from_index"]]
    assert tasks == [data["voice"] for data in raw] == ["lift the grail ", "fill a little into the pot"]


def test_sidecar_spec_pairing_objects_and_subtask_rows(built, raw):
    pick, pour = read_episode_entries(built)
    assert pick["spec"]["action"] == "pick" and pick["spec"]["target"]["kind"] == "cup"
    assert [o["kind"] for o in pick["spec"]["scene"]] == ["bowl", "cup"] and pick["spec"]["target_index"] == 1
    assert pour["spec"]["action"] == "pour" and pour["spec"]["amount"] == "little"  # amount 110 < 150
    assert pick["info"]["pair"] == PAIR[1] and pour["info"]["pair"] == PAIR[0]
    assert pick["info"]["lp_target"] == {"id": 3, "type": "cup"} and pour["info"]["lp_target"] == {"id": 19, "type": "bowl"}
    assert [(o["lp_id"], o["kind"], o["x"]) for o in pick["info"]["objects"]] == [
        (19, "bowl", raw[0]["floats"][0]), (3, "cup", raw[0]["floats"][3])
    ]  # fmt: skip
    assert pick["subtasks"] == [{"start": 0, "end": 122, "text": "lift the grail "}]
    assert pick["info"]["warnings"] == [] and pour["info"]["warnings"] == []
    dataset = LeRobotDataset("local/ds", root=built, video_backend="pyav")
    rows = dataset[0]["language_persistent"]
    assert {"style": "subtask", "content": "lift the grail "}.items() <= next(r for r in rows if r["style"] == "subtask").items()
    assert dataset.meta.features["observation.objects"]["shape"] == (30,)
    objects = dataset[0]["observation.objects"].numpy().reshape(6, 5)
    assert objects[:, 0].tolist() == [19, 23, 0, 0, 0, 0] and not objects[:, 1:].any()


def test_image_trajectory_and_raw_state_are_stored_once_per_episode(built, raw):
    for entry, data in zip(read_episode_entries(built), raw, strict=True):
        files = entry["info"]["files"]
        image = cv2.imread(str(built / files["image"]), cv2.IMREAD_COLOR)  # BGR, as LP stored it
        np.testing.assert_array_equal(image, np.asarray(data["image"], dtype=np.uint8))
        np.testing.assert_array_equal(np.load(built / files["trajectory"], allow_pickle=False), data["trajectory"])
        state_raw = np.load(built / files["state_raw"], allow_pickle=False)
        np.testing.assert_array_equal(state_raw, np.asarray(data["state/raw"], dtype=np.float32))


def test_same_input_gives_identical_data_and_two_workers_the_same(built, tmp_path):
    again = tmp_path / "again"
    assert main(["build", "languagepolicies", "--src", str(SAMPLE), "--out", str(again), "--workers", "2"]) == 0
    assert data_files(again) == data_files(built)
    assert episode_files(again) == episode_files(built)
    assert read_episode_entries(again) == read_episode_entries(built)


def test_pickle_is_refused_unless_allowed(tmp_path, capsys):
    src = tmp_path / "src"
    src.mkdir()
    shutil.copy(SAMPLE / PAIR[0], src)
    values = np.stack([np.full(7, -1.0), np.full(7, 2.0)])
    (src / "normalization_v2.pkl").write_bytes(pickle.dumps(values))
    code, _, err = run_cli(["build", "languagepolicies", "--src", src, "--out", tmp_path / "ds"], capsys)
    assert code == 2 and "normalization_v2.pkl: pickle files can run code" in err and "--allow-pickle" in err
    assert not (tmp_path / "ds").exists()
    code, out, _ = run_cli(["build", "languagepolicies", "--src", src, "--out", tmp_path / "ds", "--allow-pickle"], capsys)
    assert code == 0 and "1 without their pick/pour partner" in out
    assert read_build(tmp_path / "ds")["normalization"] == {"min": [-1.0] * 7, "max": [2.0] * 7}


def test_sentence_the_parser_reads_differently_is_a_counted_warning(raw, tmp_path, capsys):
    src = tmp_path / "src"
    src.mkdir()
    (src / "s_1.json").write_text(json.dumps({**raw[0], "name": "s", "voice": "lift the red cup"}))
    code, out, _ = run_cli(["build", "languagepolicies", "--src", src, "--out", tmp_path / "ds", "--fps", "10"], capsys)
    assert code == 0 and "1 sentence warnings" in out
    assert "warning: s_1.json: field 'voice' 'lift the red cup': our parser cannot read it" in out
    assert read_build(tmp_path / "ds")["fps"] == 10


def test_lerobot_edit_dataset_info_reads_it(built):
    info = subprocess.run([BIN / "lerobot-edit-dataset", "--repo_id", "local/ds", "--root", built,
                           "--operation.type", "info"], capture_output=True, text=True, timeout=120, check=False)  # fmt: skip
    assert info.returncode == 0, info.stderr[-2000:]
