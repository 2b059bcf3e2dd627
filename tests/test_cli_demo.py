"""``lerobot-lang demo`` end to end, and a CLI that starts fast (no torch / lerobot before a command runs)."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lerobot_lang.checkpoints import SHIPPED_LP

LEROBOT_LANG = Path(sys.executable).parent / "lerobot-lang"
HEAVY_MODULES = ("torch", "lerobot", "mujoco", "lerobot_lang.envs", "dataset_builders.sim")


def run(argv: list, timeout: float = 60) -> tuple[subprocess.CompletedProcess, float]:
    started = time.monotonic()
    result = subprocess.run([str(a) for a in argv], capture_output=True, text=True, timeout=timeout, check=False)
    return result, time.monotonic() - started


def test_parser_and_package_import_nothing_heavy():
    code = (
        "import sys, lerobot_lang, lerobot_lang.cli as cli; cli.build_parser(); "
        f"print(sorted(m for m in {HEAVY_MODULES!r} if m in sys.modules))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert result.stdout.strip() == "[]"


def test_help_is_fast():
    result, seconds = run([LEROBOT_LANG, "--help"])
    assert result.returncode == 0 and "demo" in result.stdout and "viz" in result.stdout
    assert seconds < 2, f"lerobot-lang --help took {seconds:.1f}s"
    for command in ("demo", "viz"):
        result, _ = run([LEROBOT_LANG, command, "--help"])
        assert result.returncode == 0 and "examples:" in result.stdout


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["viz", "--root", "/nonexistent"], "dataset root /nonexistent does not exist"),
        (["viz"], "the following arguments are required: --root"),
        (["viz", "--root", ".", "--episode", "x"], "invalid int value: 'x'"),
        (["demo", "--episodes", "0"], "--episodes must be >= 1, got 0"),
        (["demo", "--task", "fly"], "invalid choice: 'fly'"),
    ],
)
def test_bad_input_is_one_fast_line_exit_2(argv, message):
    result, seconds = run([LEROBOT_LANG, *argv])
    assert result.returncode == 2 and message in result.stderr and result.stdout == ""
    assert result.stderr.count("\n") == 1, result.stderr
    assert seconds < 2, f"{argv} took {seconds:.1f}s"


def test_viz_refuses_a_folder_that_is_not_a_dataset(tmp_path):
    result, _ = run([LEROBOT_LANG, "viz", "--root", tmp_path])
    assert result.returncode == 2 and "is not a LeRobot dataset (no meta/info.json)" in result.stderr


def test_demo_writes_dataset_and_rrd_and_reruns(tmp_path):
    out = tmp_path / "demo"
    result, _ = run([LEROBOT_LANG, "demo", "--out", out, "--episodes", "2", "--train-steps", "2",
                     "--shipped-episodes", "1"], timeout=500)
    assert result.returncode == 0, result.stderr[-2000:]
    dataset, rrd = out.resolve() / "dataset", out.resolve() / "local_demo_pick_pour_episode_0.rrd"
    assert (dataset / "meta" / "info.json").is_file() and rrd.is_file()
    printed = result.stdout
    assert f"dataset   {dataset}\n" in printed and f"rerun     {rrd}\n" in printed
    assert f"rerun {rrd}\n" in printed and f'LeRobotDataset("local/demo_pick_pour", root="{dataset}"' in printed
    assert re.search(r"expert success rate \d+% \(2/\d+ rollouts\)", printed)
    assert "pc_success" in printed and (out / "eval" / "eval_info.json").is_file()
    assert (out / "train" / "checkpoints" / "last" / "pretrained_model" / "config.json").is_file()
    assert f"shipped   {SHIPPED_LP}\n" in printed and (out / "shipped_eval" / "eval" / "eval_info.json").is_file()
    assert re.search(r"1 unseen pick_pour scenes \(pick, then pour\): pc_success \d+%", printed)
    assert re.search(r"rerun     (\S+shipped_lp_rollout-\d+\.rrd|no rollout picked its cup)", printed)
    assert "[libx264" not in result.stderr and "Svt[info]" not in result.stderr and "Map:" not in result.stderr

    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    assert LeRobotDataset("local/demo_pick_pour", root=dataset, video_backend="pyav").num_episodes == 2
    again, _ = run([LEROBOT_LANG, "demo", "--out", out, "--episodes", "1", "--task", "pick", "--train-steps", "0",
                    "--shipped-episodes", "0"],
                   timeout=300)
    assert again.returncode == 0, again.stderr[-2000:]
    assert LeRobotDataset("local/demo_pick", root=dataset, video_backend="pyav").num_episodes == 1
    assert (out / "local_demo_pick_episode_0.rrd").is_file()
