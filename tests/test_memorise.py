"""The scaled-down memorise-and-replay proof (issue 15, item 1; full run: ``benchmarks/memorise_replay.sh``):
LanguagePolicies trained on 2 pick demos with unmodified ``lerobot-train`` replays both, closed loop, on
their own scenes (``--env.scene_seeds`` = the demos' expert seeds)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from dataset_builders.sim import build_sim
from lerobot_lang.sidecar import read_episode_entries

BIN = Path(sys.executable).parent
CONFIGS = Path(__file__).resolve().parents[1] / "configs" / "train"


def train_and_replay(tmp_path: Path, config: str, steps: int, flags: list[str] = (), **build) -> dict:
    """Train ``config`` on 2 pick demos for ``steps`` steps, then replay them closed loop on their scenes."""
    data = build_sim("pick", 2, 0, tmp_path / "demos", camera_size=(32, 32), **build).out
    seeds = "[" + ",".join(str(e["info"]["expert_seed"]) for e in read_episode_entries(data)) + "]"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1"}
    train = [BIN / "lerobot-train", f"--config_path={CONFIGS / config}", "--dataset.repo_id=local/demos",
             f"--dataset.root={data}", f"--steps={steps}", f"--save_freq={steps}", "--log_freq=500", "--env_eval_freq=0",
             "--dataset.video_backend=frame_cache", f"--output_dir={tmp_path / 'train'}", *flags]
    done = subprocess.run([str(a) for a in train], capture_output=True, text=True, env=env, timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    bench = [BIN / "lerobot-lang", "bench", "lp", "--policy", tmp_path / "train/checkpoints/last/pretrained_model",
             "--out", tmp_path / "bench", "--task", "pick", "--protocols", "benign", "--episodes", "2", "--batch-size", "1",
             f"--policy-arg=--env.scene_seeds={seeds}", "--policy-arg=--env.observation_height=32",
             "--policy-arg=--env.observation_width=32"]
    done = subprocess.run([str(a) for a in bench], capture_output=True, text=True, env=env, timeout=300, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads((tmp_path / "bench" / "results.json").read_text())["protocols"]["benign"]


def test_languagepolicies_replays_its_two_training_demos(tmp_path):
    table = train_and_replay(tmp_path, "lp_tabletop_pick.yaml", 1500, cameras=())
    assert table["episodes"] == 2 and table["success"] == 1.0, table


def test_fcvn_replays_its_two_training_demos_from_pixels(tmp_path):
    # the image policy's proof: lossless frames (the env's renders bit for bit), FCVN-language in its CPU
    # preset (spatial-softmax trunk, joints in the head, action chunks blended by temporal ensembling)
    flags = ["--policy.conditioning=language", "--policy.image_size=32", "--env.observation_height=32",
             "--env.observation_width=32"]
    table = train_and_replay(tmp_path, "fcvn_tabletop_pick_cpu.yaml", 1500, flags, image_storage="png")
    assert table["episodes"] == 2 and table["success"] == 1.0, table
