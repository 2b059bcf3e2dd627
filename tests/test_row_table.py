"""With ``frame_cache``, every sample's own row comes from the dataset read once and equals lerobot's read."""

from __future__ import annotations

import pytest
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from dataset_builders.sim import build_sim
from lerobot_lang import frame_cache
from lerobot_lang.row_table import EpisodeRows, RowTable, TableRows, TaskNames, table_of

CAMERA = "observation.images.top"


@pytest.fixture(scope="module", params=["video", "png"])
def build(request, tmp_path_factory):
    out = tmp_path_factory.mktemp("ds") / request.param
    return build_sim("pick", 2, 0, out, camera_size=(16, 16), image_storage=request.param).out


def _equal(a: dict, b: dict, where) -> None:
    assert a.keys() == b.keys(), where
    for key, value in a.items():
        if isinstance(value, torch.Tensor):
            assert value.dtype == b[key].dtype and value.shape == b[key].shape, (where, key)
            assert torch.equal(value, b[key]), (where, key)
        else:
            assert value == b[key], (where, key)


@pytest.mark.parametrize("episodes", [None, [1]])
def test_every_sample_equals_lerobots_read(build, episodes, tmp_path, monkeypatch):
    monkeypatch.setenv(frame_cache.ENV_VAR, str(tmp_path / "cache"))
    frame_cache.install()
    lerobot = LeRobotDataset("local/pick", root=build, episodes=episodes, video_backend="pyav")
    ours = LeRobotDataset("local/pick", root=build, episodes=episodes, video_backend=frame_cache.BACKEND)
    assert len(lerobot) == len(ours) > 20
    for i in range(len(ours)):
        _equal(lerobot[i], ours[i], i)
    table = table_of(ours.reader)
    numeric = {"observation.state", "action", "observation.objects", "index", "episode_index", "timestamp"}
    assert numeric <= set(table.tensors)  # read as whole columns, not row by row
    assert (CAMERA in table.frames) == (build.name == "png")  # PNG frames decoded once; videos: the frame cache
    assert {"language_persistent", "language_events"} <= set(table.values)


def test_a_sample_does_not_share_memory_with_the_table(build, tmp_path, monkeypatch):
    monkeypatch.setenv(frame_cache.ENV_VAR, str(tmp_path / "cache"))
    frame_cache.install()
    ours = LeRobotDataset("local/pick", root=build, video_backend=frame_cache.BACKEND)
    first = ours[3]
    first["observation.state"] += 100.0
    first["language_events"].append("changed")
    _equal(LeRobotDataset("local/pick", root=build, video_backend="pyav")[3], ours[3], 3)
    # the stand-ins live only inside a sample's read: the dataset and its metadata are lerobot's again
    assert not isinstance(ours.reader.hf_dataset, TableRows) and not isinstance(ours.meta.episodes, EpisodeRows)
    assert not isinstance(ours.meta.tasks, TaskNames)


def test_the_table_is_rebuilt_when_the_reader_gets_a_new_hf_dataset(build, tmp_path, monkeypatch):
    monkeypatch.setenv(frame_cache.ENV_VAR, str(tmp_path / "cache"))
    frame_cache.install()
    ours = LeRobotDataset("local/pick", root=build, video_backend=frame_cache.BACKEND)
    ours[0]
    table = table_of(ours.reader)
    assert isinstance(table, RowTable) and table_of(ours.reader) is table
    ours.reader.hf_dataset = ours.reader.hf_dataset.select(range(10))
    assert table_of(ours.reader) is not table and table_of(ours.reader).length == 10
