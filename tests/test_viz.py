"""Rerun export: lerobot's visualize_dataset frames plus our detections / language, on its timelines."""

from __future__ import annotations

import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from conftest import fake_episode

from dataset_builders.sim import build_sim
from lerobot_lang.cli import main
from lerobot_lang.sidecar import read_episode_entries
from lerobot_lang.tasks import Protocol
from lerobot_lang.viz.rerun_episode import (
    VizInputError,
    WithoutLanguage,
    check_episode,
    record_episode,
)

RERUN = Path(sys.executable).parent / "rerun"
FRAME_ENTITIES = ["/observation.images.top", "/action", "/state", "/observation.images.top/detections"]
LANGUAGE_ENTITIES = ["/language/task", "/language/subtask", "/language/interjection"]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    """3 fake episodes (16x16 camera, every one with an interjection) built by the real writer."""
    out = tmp_path_factory.mktemp("viz") / "ds"
    build_sim("pick", 3, 0, out, camera_size=(16, 16), protocol=Protocol(interjection=True),
              episode_source=fake_episode)
    return out


def read_rrd(path: Path) -> tuple[set[str], dict[str, list], dict[str, set[str]]]:
    """(entity paths, frame_index values per temporal entity, timelines per temporal entity)."""
    import rerun.experimental as rx

    entities = set(rx.RrdReader(path).store().schema().entity_paths())
    frames, timelines = defaultdict(list), defaultdict(set)
    for chunk in rx.RrdReader(path).stream().to_chunks():
        if chunk.is_static or chunk.entity_path.startswith("/__"):
            continue
        timelines[chunk.entity_path] |= set(chunk.timeline_names)
        frames[chunk.entity_path] += chunk.to_record_batch().column("frame_index").to_pylist()
    return entities, frames, timelines


def test_rrd_has_lerobot_frames_and_our_entities(dataset, tmp_path):
    import rerun.experimental as rx

    rrd = record_episode(dataset, 1, out_dir=tmp_path)
    assert rrd == tmp_path / "local_ds_episode_1.rrd" and rrd.stat().st_size > 0
    length = read_episode_entries(dataset)[1]["length"]
    entities, frames, timelines = read_rrd(rrd)
    assert set(FRAME_ENTITIES + LANGUAGE_ENTITIES + ["/language/task_aug", "/language/spec"]) <= entities
    for entity in FRAME_ENTITIES:
        assert sorted(frames[entity]) == list(range(length)), entity
    for entity in FRAME_ENTITIES + LANGUAGE_ENTITIES:
        assert {"frame_index", "timestamp"} <= timelines[entity], entity
    entry = read_episode_entries(dataset)[1]
    assert frames["/language/subtask"] == [s["start"] for s in entry["subtasks"]]
    assert frames["/language/interjection"] == [i["frame"] for i in entry["interjections"]]
    verify = subprocess.run([RERUN, "rrd", "verify", rrd], capture_output=True, text=True, timeout=60, check=False)
    assert verify.returncode == 0, verify.stderr
    assert len(rx.RrdReader(rrd).blueprints()) == 1


def test_predicted_actions_and_attention(dataset, tmp_path):
    length = read_episode_entries(dataset)[0]["length"]
    rrd = record_episode(dataset, 0, out_dir=tmp_path, predicted_actions=np.zeros((length, 7)),
                         attention=np.full((length, 6), 1 / 6), compress_images=True)
    entities, frames, _ = read_rrd(rrd)
    assert {"/action/pred", "/attention"} <= entities
    assert sorted(frames["/action/pred"]) == list(range(length))
    with pytest.raises(ValueError, match="predicted_actions must be"):
        record_episode(dataset, 0, out_dir=tmp_path, predicted_actions=np.zeros((length - 1, 7)))


def test_without_language_collates(dataset):
    import torch
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("local/ds", root=dataset, episodes=[0], video_backend="pyav")
    assert {"language_persistent", "language_events"} <= set(ds[0])
    view = WithoutLanguage(ds)
    assert len(view) == len(ds) and view.repo_id == "local/ds" and view.fps == ds.fps
    assert not {"language_persistent", "language_events"} & set(view[0])
    batch = next(iter(torch.utils.data.DataLoader(view, batch_size=4)))
    assert batch["action"].shape == (4, 7)


def test_check_episode(dataset, tmp_path):
    assert check_episode(dataset, 2)["total_episodes"] == 3
    with pytest.raises(VizInputError, match=r"episode 3 is out of range: .* has episodes 0\.\.2"):
        check_episode(dataset, 3)
    with pytest.raises(VizInputError, match="out of range"):
        check_episode(dataset, -1)
    with pytest.raises(VizInputError, match="is not a LeRobot dataset"):
        check_episode(tmp_path, 0)
    with pytest.raises(VizInputError, match="does not exist"):
        check_episode(tmp_path / "missing", 0)


def test_viz_command(dataset, tmp_path, capsys):
    assert main(["viz", "--root", str(dataset), "--episode", "2", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out.strip()
    assert out == str((tmp_path / "local_ds_episode_2.rrd").resolve()) and Path(out).is_file()
    assert main(["viz", "--root", str(dataset), "--episode", "7"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "episode 7 is out of range" in err
