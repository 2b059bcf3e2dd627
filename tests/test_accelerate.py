"""Training that scales out (issue 17): unmodified lerobot-train in 2 processes under ``accelerate launch``
(DDP over gloo on the CPU, lerobot's documented multi-GPU path) for LanguagePolicies and an image policy
whose discriminator steps inside ``forward`` (``vaegan_mdn``).

accelerate 1.16's ``--cpu`` flag picks its single-process launcher (several CPU processes need mpirun
there); ``--multi_gpu`` picks the torchrun launcher, and with ``--policy.device=cpu`` lerobot creates
``Accelerator(cpu=True)``, which then runs DDP over gloo (``DistributedType.MULTI_CPU``)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from dataset_builders.sim import build_sim

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


@pytest.fixture(scope="module")
def pick_png(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("accelerate") / "pick"
    return build_sim("pick", 2, 0, root, camera_size=(32, 32), image_storage="png").out


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def accelerate_train(args: list, out: Path) -> subprocess.CompletedProcess:
    launch = [BIN / "accelerate", "launch", "--multi_gpu", "--num_processes", "2", "--num_machines", "1",
              "--mixed_precision", "no", "--dynamo_backend", "no", "--main_process_port", str(free_port())]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    command = [*launch, BIN / "lerobot-train", *args, "--policy.device=cpu", "--steps=2", "--save_freq=2", "--log_freq=1",
               "--num_workers=0", f"--output_dir={out}"]
    return subprocess.run([str(a) for a in command], check=False, capture_output=True, text=True, timeout=600, cwd=REPO, env=env)


@pytest.mark.parametrize(
    "policy_args",
    [
        ["--config_path", "configs/train/lp_tabletop_pick.yaml", "--policy.max_length=64", "--batch_size=2"],
        ["--config_path", "configs/train/vaegan_mdn_tabletop_pick_cpu.yaml", "--policy.widths=[8,8,16,16]",
         "--policy.latent_dim=8", "--policy.motor_hidden=16", "--policy.mdn_components=3", "--batch_size=2"],
    ],
    ids=["languagepolicies", "vaegan_mdn"],
)
def test_lerobot_train_runs_on_two_processes_with_accelerate(pick_png, tmp_path, policy_args):
    out = tmp_path / "train"
    result = accelerate_train([*policy_args, "--dataset.repo_id=local/pick", f"--dataset.root={pick_png}",
                               "--dataset.video_backend=frame_cache"], out)
    assert result.returncode == 0, result.stderr[-4000:]
    logs = result.stdout + result.stderr
    assert "Effective batch size: 2 x 2 = 4" in logs, logs[-2000:]
    state = json.loads((out / "checkpoints" / "last" / "training_state" / "training_step.json").read_text())
    assert state["step"] == 2
    assert (out / "checkpoints" / "last" / "pretrained_model" / "model.safetensors").is_file()
