"""Every script in ``examples/`` runs as a user would run it (a subprocess, the venv's bin on PATH), on
tiny data, and leaves the outputs it promises.

The examples are independent processes, so a module-scoped pool runs them two at a time (this
machine has 2 cores): the sim dataset of example 01 first, beside the LP conversion (03); then the
examples that take that dataset (02, 04, 05, 06). Each test waits for its own example and asserts
on what it wrote. Only the jobs of the selected tests are started.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"
FIXTURES = next((p for p in (Path(__file__).resolve().parents[2] / "shared/fixtures", Path("/work/shared/fixtures"))
                 if p.is_dir()), Path("/work/shared/fixtures"))  # ../shared of the checkout, else the workplace's
LP_SAMPLE = FIXTURES / "languagepolicies_sample"
ASOR_SPRITES = FIXTURES / "asor_objects_grid"
BIN = Path(sys.executable).parent
TIMEOUT = 300

# Tiny sizes for every example (the scripts' defaults are real-sized).
TINY = {"EPISODES": "2", "CAMERA": "32x32", "WORKERS": "1", "STEPS": "3", "BATCH_SIZE": "4",
        "EVAL_EPISODES": "1", "EPISODE_LENGTH": "10", "MC_SAMPLES": "4", "OPEN": "0"}

def make_non_sim_dataset(root: Path) -> Path:
    """A LeRobot dataset not from our sim (camera "wrist", 48x64 video, 3-d state); episode 0 shows
    the empty table, as ``augment asor-clutter --empty-episode 0`` expects."""
    import numpy as np
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    features = {
        "observation.state": {"dtype": "float32", "shape": (3,), "names": ["a", "b", "c"]},
        "action": {"dtype": "float32", "shape": (3,), "names": ["a", "b", "c"]},
        "observation.images.wrist": {"dtype": "video", "shape": (48, 64, 3), "names": ["height", "width", "channels"]},
    }
    ds = LeRobotDataset.create(repo_id="local/wrist", fps=10, features=features, root=root, use_videos=True)
    for episode, length in enumerate((8, 6)):
        for t in range(length):
            frame = np.full((48, 64, 3), 40 + 20 * episode, np.uint8)
            frame[:, : 8 * t + 8] = 200  # a bar sweeping like an arm
            ds.add_frame({"observation.state": np.array([t, t / 2, 0.0], np.float32), "action": np.zeros(3, np.float32),
                          "observation.images.wrist": frame, "task": "empty table" if episode == 0 else "pick it"})
        ds.save_episode()
    ds.finalize()
    return root


class Examples:
    """Runs the example scripts in a 2-worker pool; ``result(name)`` waits for one."""

    def __init__(self, work: Path, wanted: set[str]):
        self.work, self.wanted = work, wanted
        self.env = {**os.environ, **TINY, "PATH": f"{BIN}{os.pathsep}{os.environ['PATH']}", "MUJOCO_GL": "egl",
                    "HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": "1", "HF_HOME": str(work / "hf_home"),
                    "HF_LEROBOT_HOME": str(work / "hf_lerobot_home")}
        self.sim = work / "pick"
        self.pool = ThreadPoolExecutor(max_workers=2)
        self.jobs: dict[str, Future] = {}

    def run(self, argv: list, log: str, **env) -> subprocess.CompletedProcess:
        """One command from ``work`` (not the repo: the examples must not need it as cwd)."""
        started = time.monotonic()
        result = subprocess.run([str(a) for a in argv], cwd=self.work, env={**self.env, **env}, capture_output=True,
                                text=True, timeout=TIMEOUT, check=False)
        seconds = time.monotonic() - started
        (self.work / f"{log}.log").write_text(f"{seconds:.0f}s\n{result.stdout}{result.stderr}")
        return result

    def example(self, script: str, *args, **env) -> subprocess.CompletedProcess:
        return self.run(["bash", EXAMPLES / script, *args], script, **env)

    def submit(self, name: str, script: str, *args, **env) -> None:
        self.jobs[name] = self.pool.submit(self.example, script, *args, **env)

    def start(self) -> None:
        self.submit("01", "01_build_sim_dataset.sh", self.sim)
        if "03" in self.wanted:
            self.submit("03", "03_convert_languagepolicies.sh", LP_SAMPLE, self.work / "lp")
        if "04" in self.wanted:  # in this process, while the pool runs 01 and 03
            make_non_sim_dataset(self.work / "wrist")
        if self.wanted & {"02", "04", "05", "06"}:
            built = self.jobs["01"].result()
            assert built.returncode == 0, built.stderr[-4000:]
        if "02" in self.wanted:
            self.submit("02", "02_train_eval_languagepolicies.sh", self.sim, OUT=str(self.work / "lp_pick"))
        if "04" in self.wanted:
            self.submit("04", "04_asor_clutter.sh", self.work / "wrist", ASOR_SPRITES, self.work / "wrist_asor",
                        SIM_DS=str(self.sim), WORK=str(self.work / "asor"))
        if "05" in self.wanted:
            self.submit("05", "05_rerun_recording.sh", self.sim, self.work / "rrd" / "pick_0.rrd")
        if "06" in self.wanted:
            self.submit("06", "06_push_dry_run.sh", self.sim, "me/tiny_pick")

    def result(self, name: str) -> subprocess.CompletedProcess:
        result = self.jobs[name].result()
        assert result.returncode == 0, f"example {name} failed:\n{result.stderr[-4000:]}"
        return result


@pytest.fixture(scope="module")
def examples(request, tmp_path_factory):
    here = request.module.__name__
    wanted = {item.name.split("_")[1] for item in request.session.items if item.module.__name__ == here}
    runner = Examples(tmp_path_factory.mktemp("examples"), wanted)
    runner.start()
    yield runner
    runner.pool.shutdown(wait=True, cancel_futures=True)


def load(repo_id: str, root: Path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(repo_id, root=root, video_backend="pyav")


def test_01_build_sim_dataset_and_load_it(examples):
    out = examples.result("01").stdout
    assert "wrote 2 'pick' episodes" in out and "local/pick: 2 episodes" in out
    assert "observation.images.top       float32 (3, 32, 32)" in out
    assert "observation.objects          float32 (30,)" in out
    task = next(line for line in out.splitlines() if line.startswith("task: ")).removeprefix("task: ")
    ds = load("local/pick", examples.sim)
    assert ds.num_episodes == 2 and ds[0]["task"] == task and ds[0]["observation.state"].shape == (7,)


def test_02_train_and_eval_languagepolicies(examples):
    out = examples.result("02").stdout
    run = examples.work / "lp_pick"
    config = json.loads((run / "train/checkpoints/last/pretrained_model/config.json").read_text())
    assert config["type"] == "languagepolicies" and config["train_on_subtasks"] is True  # the YAML's settings
    assert json.loads((run / "train/checkpoints/last/training_state/training_step.json").read_text())["step"] == 3
    overall = json.loads((run / "eval/eval_info.json").read_text())["overall"]
    assert overall["n_episodes"] == 1 and 0.0 <= overall["pc_success"] <= 100.0
    assert len(list((run / "eval/videos").glob("*/*.mp4"))) == 1
    assert "success " in out and "over 1 episodes" in out


def test_03_convert_languagepolicies_and_check(examples):
    out = examples.result("03").stdout
    assert "wrote 2 LanguagePolicies episodes" in out and "PASSED" in out
    ds = load("local/lp", examples.work / "lp")
    assert ds.num_episodes == 2 and ds[0]["observation.state"].shape == (7,) and ds[0]["task"]
    assert len(list((examples.work / "lp/meta/lerobot_lang/episode_files").glob("*/image.png"))) == 2


def test_04_asor_clutter_on_any_dataset_and_on_sim(examples):
    examples.result("04")
    work = examples.work
    for root, source, cam, empty, sprites in (
        (work / "wrist_asor", work / "wrist", "wrist", {"source": "episodes", "episodes": [0]}, str(ASOR_SPRITES)),
        (work / "asor/pick_asor_sim", examples.sim, "top", {"source": "sim"}, "sim"),
    ):
        ds = load(f"local/{root.name}", root)
        assert ds.num_frames == load(f"local/{source.name}", source).num_frames
        frame = ds[0]
        for stream in ("da", "e", "ea", "eac"):
            assert frame[f"observation.images.{cam}_asor_{stream}"].shape == frame[f"observation.images.{cam}"].shape
        assert frame["observation.asor_target"].shape == (2,)
        info = json.loads((root / "meta/lerobot_lang/asor.json").read_text())
        assert {key: info["empty"].get(key) for key in empty} == empty
        assert info["sprites"]["source"] in (sprites, str(Path(sprites).resolve())), info["sprites"]["source"]


def test_05_rerun_recording(examples):
    out = examples.result("05").stdout
    rrd = examples.work / "rrd" / "pick_0.rrd"
    assert rrd.is_file() and rrd.stat().st_size > 10_000
    assert f"rerun {rrd}" in out


def test_06_push_dry_run(examples):
    out = examples.result("06").stdout
    assert "dry run: the check passed" in out and "datasets/me/tiny_pick" in out
    for name in ("data/chunk-000/file-000.parquet", "meta/info.json", "videos/observation.images.top/"):
        assert name in out
    assert "---- README.md ----" in out and "LeRobot" in out
