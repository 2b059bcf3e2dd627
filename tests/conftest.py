"""Hermetic environment for every test, plus fake episode sources that need no simulator.

The fake sources live here (not in a test module) so that spawned shard workers and the
subprocesses of the CLI tests can import them by name (``conftest``) without side effects.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import pytest

from lerobot_lang.envs.episode import EpisodeRecord, Interjection, Subtask
from lerobot_lang.tasks import Protocol

_session_dir: Path | None = None


def _hermetic_env(root: Path) -> dict[str, str]:
    return {
        "HF_HOME": str(root / "hf_home"),
        "HF_LEROBOT_HOME": str(root / "hf_lerobot_home"),
        "LEROBOT_LANG_FRAME_CACHE": str(root / "frame_cache"),
        "HF_HUB_OFFLINE": "1",
        "MUJOCO_GL": "egl",
    }


def pytest_configure(config):
    """Point the HF caches at a session temp dir before any test module imports lerobot/datasets."""
    global _session_dir
    _session_dir = Path(tempfile.mkdtemp(prefix="lerobot_lang_tests_"))
    os.environ.update(_hermetic_env(_session_dir))


def pytest_unconfigure(config):
    if _session_dir is not None:
        shutil.rmtree(_session_dir, ignore_errors=True)


@pytest.fixture(autouse=True)
def hermetic_env(tmp_path, monkeypatch):
    """Per-test HF caches for subprocesses (in-process libraries already read the session ones)."""
    for name, value in _hermetic_env(tmp_path / "env").items():
        monkeypatch.setenv(name, value)


def run_cli(argv: Sequence, capsys) -> tuple[int, str, str]:
    """Run ``lerobot-lang`` in-process; return (exit code, stdout, stderr)."""
    from lerobot_lang.cli import main

    try:
        code = main([str(a) for a in argv])
    except SystemExit as exit_:
        code = exit_.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def fake_episode(
    task: str, seed: int, camera_size: tuple[int, int] = (16, 16), protocol: Protocol | None = None,
    cameras: Sequence[str] = ("top",),
) -> EpisodeRecord:
    """A small random episode shaped like the scripted expert's (deterministic for a seed).

    About one seed in four "fails", so builders must re-draw.
    """
    rng = np.random.default_rng(seed)
    length = int(rng.integers(10, 31))
    grasp = length // 2
    frames = {
        "observation.state": rng.standard_normal((length, 7)).astype(np.float32),
        "action": rng.standard_normal((length, 7)).astype(np.float32),
        "observation.objects": rng.random((length, 30)).astype(np.float32),  # 6 detection rows of 5, flat
    }
    for camera in cameras:
        frames[f"observation.images.{camera}"] = rng.integers(0, 256, (length, *camera_size, 3), dtype=np.uint8)
    color = ["red", "green", "blue"][seed % 3]
    interjections = []
    if protocol is not None and protocol.interjection:
        interjections = [Interjection(frame=grasp - 2, text="no, take the yellow cup instead")]
    return EpisodeRecord(
        frames=frames,
        task=f"{task} the {color} cup",
        spec={"action": task, "target": {"type": "cup", "color": color}, "amount": None, "seed": seed},
        task_aug=[f"{verb} the {color} cup" for verb in ("grab", "lift", "take", "get", "raise up")],
        subtasks=[Subtask(0, grasp, f"reach the {color} cup"), Subtask(grasp, length, f"lift the {color} cup")],
        interjections=interjections,
        success=bool(rng.random() > 0.25),
        info={"length_drawn": length},
    )


def fake_records(indices: Sequence[int], interjection_every: int = 0) -> Iterator[EpisodeRecord]:
    """One fake episode per index (seed = index); every ``interjection_every``-th has an interjection."""
    for index in indices:
        interjection = interjection_every > 0 and index % interjection_every == 0
        yield fake_episode("pick", index, protocol=Protocol(interjection=interjection))


def slow_fake_episode(task: str, seed: int, camera_size=(16, 16), protocol: Protocol | None = None,
                      cameras: Sequence[str] = ("top",)) -> EpisodeRecord:
    """:func:`fake_episode` that takes half a second, to kill a build mid-way."""
    time.sleep(0.5)
    return fake_episode(task, seed, camera_size, protocol, cameras)
