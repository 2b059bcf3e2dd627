"""With ``frame_cache``, a sample's delta window comes from one table read and equals lerobot's own reads."""

from __future__ import annotations

import pytest
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from dataset_builders.sim import build_sim
from lerobot_lang import delta_rows, frame_cache

WINDOW = [-0.1, -0.05, 0.0]  # two frames back at 20 fps, padded at each episode's start


@pytest.fixture(scope="module", params=["video", "png"])
def build(request, tmp_path_factory):
    out = tmp_path_factory.mktemp("ds") / request.param
    return build_sim("pick", 2, 0, out, camera_size=(16, 16), image_storage=request.param).out


CHUNK = [0.05 * k for k in range(5)]  # an action chunk: the next 5 steps, padded at each episode's end


def _windows(root, backend, episodes=None, action_window=WINDOW):
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    meta = LeRobotDatasetMetadata("local/pick", root=root)
    windows = {k: WINDOW for k in meta.features if k.startswith("observation.")}
    return LeRobotDataset("local/pick", root=root, episodes=episodes, video_backend=backend,
                          delta_timestamps={**windows, "action": action_window})


@pytest.mark.parametrize("episodes,action_window", [(None, WINDOW), ([1], WINDOW), (None, CHUNK)])
def test_one_read_windows_equal_lerobots_per_key_reads(build, episodes, action_window, tmp_path, monkeypatch):
    monkeypatch.setenv(frame_cache.ENV_VAR, str(tmp_path / "cache"))
    frame_cache.install()
    lerobot = _windows(build, "pyav", episodes, action_window)
    ours = _windows(build, frame_cache.BACKEND, episodes, action_window)
    assert len(lerobot) == len(ours) > 20
    for i in list(range(4)) + list(range(len(ours) - 3, len(ours))):  # padded starts, the episode's end
        a, b = lerobot[i], ours[i]
        assert a.keys() == b.keys()
        for key, value in a.items():
            if isinstance(value, torch.Tensor):
                assert value.dtype == b[key].dtype and torch.equal(value, b[key]), (i, key)
            else:
                assert value == b[key], (i, key)


def test_other_backends_keep_lerobots_reads(build, monkeypatch):
    frame_cache.install()
    frame_cache.install()  # idempotent
    calls = []
    monkeypatch.setattr(delta_rows, "query_rows_once", lambda *a: calls.append(a) or {})
    _windows(build, "pyav")[5]
    assert calls == []


def test_spawned_loader_processes_install_the_backend_themselves(build, tmp_path, monkeypatch):
    """lerobot-train starts DataLoader workers with spawn: a fresh interpreter without our plugin."""
    monkeypatch.setenv(frame_cache.ENV_VAR, str(tmp_path / "cache"))
    frame_cache.install()
    ours = _windows(build, frame_cache.BACKEND)
    assert isinstance(ours.reader._video_backend, frame_cache.BackendName)
    from lerobot.utils.collate import lerobot_collate_fn

    loader = torch.utils.data.DataLoader(ours, batch_size=4, num_workers=1, multiprocessing_context="spawn",
                                         collate_fn=lerobot_collate_fn)
    batch = next(iter(loader))
    expected = lerobot_collate_fn([_windows(build, "pyav")[i] for i in range(4)])
    for key, value in expected.items():
        if isinstance(value, torch.Tensor):
            assert torch.equal(value, batch[key]), key
