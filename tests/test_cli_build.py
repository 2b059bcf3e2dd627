"""``lerobot-lang build sim`` and ``build_sim``: input errors, expert re-draws, sharding, killed builds."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import fake_episode, run_cli, slow_fake_episode
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from dataset_builders.scaleout import ScaleOut
from dataset_builders.sim import (
    ATTEMPTS_PER_EPISODE,
    ExpertGaveUp,
    build_sim,
    expert_seed,
)
from lerobot_lang.sidecar import read_build, read_episode_entries
from lerobot_lang.tasks import Protocol

LEROBOT_LANG = Path(sys.executable).parent / "lerobot-lang"
TESTS_DIR = Path(__file__).parent


def tree(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if not p.is_relative_to(root / "env"))


def build_args(out: Path, *extra: str) -> list:
    return ["build", "sim", "--task", "pick", "--episodes", "2", "--out", out, *extra]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--task", "fly"], "invalid choice: 'fly'"),
        (["--protocol", "gravity=2"], "unknown protocol 'gravity'"),
        (["--protocol", "clutter=many"], "protocol clutter needs an integer"),
        (["--episodes", "0"], "episodes must be an integer >= 1, got 0"),
        (["--workers", "0"], "workers must be an integer >= 1"),
        (["--executor", "slurm"], "a slurm build needs a partition (--slurm-partition)"),
        (["--shards", "0"], "shards must be an integer >= 1"),
        (["--camera-size", "128"], "expected HxW such as 128x128"),
        (["--camera-size", "15x16"], "even integers in 16..1024"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(extra, message, tmp_path, capsys):
    before = tree(tmp_path)
    code, _, err = run_cli(build_args(tmp_path / "ds", *extra), capsys)
    assert code == 2 and message in err
    assert err.strip().count("\n") == 0, err
    assert tree(tmp_path) == before


def test_existing_out_is_refused(tmp_path, capsys):
    out = tmp_path / "ds"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    code, _, err = run_cli(build_args(out), capsys)
    assert code == 2 and f"output directory {out} already exists" in err and "--overwrite" in err
    code, _, err = run_cli(build_args(out, "--overwrite"), capsys)
    assert code == 2 and "not a LeRobot dataset" in err
    assert tree(tmp_path) == ["ds", "ds/keep.txt"]


def test_console_script_exit_code():
    result = subprocess.run([LEROBOT_LANG, "build", "sim", "--task", "fly"], capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 2 and result.stderr.startswith("lerobot-lang build sim: error:")


def test_help_has_examples(capsys):
    code, out, _ = run_cli(["build", "sim", "--help"], capsys)
    assert code == 0 and "examples:" in out and "--protocol clutter=3" in out and "pick_pour" in out


def test_build_sim_keeps_successful_demos(tmp_path):
    protocol = Protocol(interjection=True, clutter=3)
    report = build_sim("pick", 4, 7, tmp_path / "ds", protocol=protocol, episode_source=fake_episode, 
                       camera_size=(16, 16))
    entries = read_episode_entries(report.out)
    assert report.episodes == 4 and all(e["success"] for e in entries)
    assert report.attempts == sum(e["info"]["expert_attempts"] for e in entries) > 4  # some fake demos fail
    assert report.success_rate == pytest.approx(4 / report.attempts)
    for index, entry in enumerate(entries):
        seed = expert_seed(7, index, entry["info"]["expert_attempts"] - 1)
        assert entry["info"]["expert_seed"] == seed and entry["spec"] == fake_episode("pick", seed).spec
    build = read_build(report.out)
    assert build["seed"] == 7 and build["protocols"] == ["clutter=3", "interjection"] and build["fps"] == 20
    assert build["command"].startswith("lerobot-lang build sim --task pick --episodes 4 --seed 7")
    ds = LeRobotDataset("local/ds", root=report.out, video_backend="pyav")
    frame = entries[0]["interjections"][0]["frame"]
    assert any(row["style"] == "interjection" for row in ds[frame]["language_events"])


def test_build_sim_is_independent_of_worker_count(tmp_path):
    one = build_sim("push", 3, 1, tmp_path / "one", episode_source=fake_episode, camera_size=(16, 16))
    two = build_sim("push", 3, 1, tmp_path / "two", scale=ScaleOut(workers=2), episode_source=fake_episode, camera_size=(16, 16))
    assert read_episode_entries(one.out) == read_episode_entries(two.out)


def always_failing_episode(task, seed, camera_size=(16, 16), protocol=None, cameras=("top",)):
    record = fake_episode(task, seed, camera_size, protocol, cameras)
    record.success = False
    return record


def test_build_sim_gives_up_on_a_failing_expert(tmp_path):
    with pytest.raises(ExpertGaveUp, match=f"{ATTEMPTS_PER_EPISODE * 2} rollouts gave only 0 successful demos"):
        build_sim("pour", 2, 0, tmp_path / "ds", episode_source=always_failing_episode, camera_size=(16, 16))
    assert tree(tmp_path) == []


def wait_for(condition, process: subprocess.Popen, log: Path, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert process.poll() is None, f"build exited early: {log.read_text()[-3000:]}"
        assert time.monotonic() < deadline, f"build did not start writing: {log.read_text()[-3000:]}"
        time.sleep(0.1)


def test_killed_build_leaves_no_output_and_the_next_build_cleans_up(tmp_path):
    out = tmp_path / "ds"
    script = (
        f"import sys; sys.path.insert(0, {str(TESTS_DIR)!r})\n"
        "from conftest import slow_fake_episode\n"
        "from dataset_builders.sim import build_sim\n"
        f"build_sim('pick', 40, 0, {str(out)!r}, camera_size=(16, 16), episode_source=slow_fake_episode)\n"
    )
    log = tmp_path / "build.log"
    with log.open("w") as log_file:
        build = subprocess.Popen([sys.executable, "-c", script], stdout=log_file, stderr=subprocess.STDOUT)
    try:
        wait_for(lambda: list(tmp_path.glob(".ds.partial-*/dataset/data")), build, log, timeout=120)
    finally:
        build.kill()
        build.wait()
    assert not out.exists() and len(list(tmp_path.glob(".ds.partial-*"))) == 1

    report = build_sim("pick", 2, 0, out, camera_size=(16, 16), episode_source=slow_fake_episode)
    assert report.episodes == 2 and list(tmp_path.glob(".ds.partial-*")) == []


def test_cli_builds_with_the_scripted_expert_and_the_same_seed_gives_identical_data(tmp_path):
    parquet = {}
    for name in ("a", "b"):
        out = tmp_path / name
        argv = [LEROBOT_LANG, *build_args(out, "--seed", "0", "--camera-size", "64x64")]
        result = subprocess.run([str(a) for a in argv], capture_output=True, text=True, timeout=600, check=False)
        assert result.returncode == 0, result.stderr[-3000:]
        assert "expert success rate" in result.stdout
        parquet[name] = {p.relative_to(out): p.read_bytes() for p in sorted(out.glob("data/**/*.parquet"))}
    ds = LeRobotDataset("local/pick", root=tmp_path / "a", video_backend="pyav")
    assert ds.num_episodes == 2 and ds[0]["observation.images.top"].shape == (3, 64, 64)
    assert any(row["style"] == "subtask" for row in ds[0]["language_persistent"])
    assert sum(row["style"] == "task_aug" for row in ds[0]["language_persistent"]) >= 5
    assert parquet["a"] and parquet["a"] == parquet["b"]
