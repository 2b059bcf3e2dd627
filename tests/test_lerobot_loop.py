"""The loop a LeRobot user runs: build sim data -> unmodified lerobot-train -> lerobot-eval on lang_tabletop.

A tiny ACT (lerobot's own policy, backbone from scratch) stands in for our policies, which later
issues add; the point here is the env and dataset contract with lerobot's scripts.
"""

import json
import subprocess
import sys
from pathlib import Path

BIN = Path(sys.executable).parent


def run(argv: list, cwd: Path) -> None:
    result = subprocess.run([str(a) for a in argv], capture_output=True, text=True, timeout=600, cwd=cwd, check=False)
    assert result.returncode == 0, result.stderr[-4000:]


def test_build_train_eval_with_lerobot_scripts(tmp_path):
    data = tmp_path / "ds"
    run([BIN / "lerobot-lang", "build", "sim", "--task", "pick", "--episodes", "2", "--seed", "0",
         "--camera-size", "64x64", "--out", data], tmp_path)
    run([BIN / "lerobot-train", "--dataset.repo_id=local/ds", f"--dataset.root={data}", "--dataset.video_backend=pyav",
         "--policy.type=act", "--policy.pretrained_backbone_weights=null", "--policy.dim_model=32",
         "--policy.dim_feedforward=64", "--policy.n_encoder_layers=1", "--policy.n_decoder_layers=1",
         "--policy.chunk_size=4", "--policy.n_action_steps=4", "--policy.device=cpu", "--policy.push_to_hub=false",
         "--steps=2", "--batch_size=2", "--num_workers=0", "--save_freq=2", "--log_freq=1",
         f"--output_dir={tmp_path / 'train'}"], tmp_path)
    checkpoint = tmp_path / "train" / "checkpoints" / "last" / "pretrained_model"
    run([BIN / "lerobot-eval", f"--policy.path={checkpoint}", "--policy.device=cpu", "--env.type=lang_tabletop",
         "--env.task=pick", "--env.observation_height=64", "--env.observation_width=64", "--env.episode_length=10",
         "--eval.n_episodes=2", "--eval.batch_size=2", f"--output_dir={tmp_path / 'eval'}"], tmp_path)
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 2 and 0.0 <= info["overall"]["pc_success"] <= 100.0
    assert len(list((tmp_path / "eval" / "videos").glob("*/*.mp4"))) == 2
