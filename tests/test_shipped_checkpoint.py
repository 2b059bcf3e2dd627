"""The LanguagePolicies checkpoint shipped in the package loads offline, acts, and runs under lerobot-eval."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
from safetensors import safe_open

from lerobot_lang.checkpoints import SHIPPED_LP, shipped_metrics

BIN = Path(sys.executable).parent
PROVENANCE_KEYS = {"command", "data", "date", "machine", "training", "metrics", "summary"}


def test_it_is_small_self_describing_and_holds_no_text_encoder_table():
    files = {p.name for p in SHIPPED_LP.iterdir()}
    assert {"config.json", "model.safetensors", "policy_preprocessor.json", "policy_postprocessor.json",
            "provenance.json"} <= files and "train_config.json" not in files
    assert sum(p.stat().st_size for p in SHIPPED_LP.iterdir()) <= 5 * 2**20
    with safe_open(str(SHIPPED_LP / "model.safetensors"), framework="pt") as f:
        assert not [k for k in f.keys() if "embedding" in k or "table" in k]  # MiniLM's table comes from its package
    provenance = shipped_metrics()
    assert PROVENANCE_KEYS <= set(provenance) and 0.0 <= provenance["metrics"]["benign"]["Pick"] <= 1.0
    assert json.loads((SHIPPED_LP / "config.json").read_text())["type"] == "languagepolicies"


def test_it_loads_and_acts_in_lang_tabletop():
    import torch

    from lerobot_lang.envs import LangTabletopEnv
    from lerobot_lang.envs.sim import JOINT_LIMITS
    from lerobot_lang.viz.policy_replay import load_policy

    policy, pre, post = load_policy(SHIPPED_LP)
    env = LangTabletopEnv("pick_pour", subtask_commands=True)
    obs, _ = env.reset(seed=3)
    policy.reset()
    with torch.inference_mode():
        for _ in range(5):
            batch = pre({"observation.state": torch.from_numpy(obs["agent_pos"])[None],
                         "observation.objects": torch.from_numpy(obs["objects"])[None], "task": [env.task_description]})
            action = post(policy.select_action(batch))[0].numpy()
            assert action.shape == (7,) and np.isfinite(action).all()
            obs, *_ = env.step(np.clip(action, JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1]))
    assert policy.last_attention.shape == (1, 6)
    env.close()


def test_lerobot_eval_runs_it_offline(tmp_path):
    result = subprocess.run([str(BIN / "lerobot-eval"), f"--policy.path={SHIPPED_LP}", "--policy.device=cpu",
                             "--policy.mc_samples=8", "--env.type=lang_tabletop", "--env.task=pick_pour",
                             "--env.subtask_commands=true", "--env.episode_length=15", "--eval.n_episodes=1",
                             "--eval.batch_size=1", f"--output_dir={tmp_path / 'eval'}"],
                            capture_output=True, text=True, timeout=600, env={**__import__("os").environ,
                                                                               "HF_HUB_OFFLINE": "1"})
    assert result.returncode == 0, result.stderr[-3000:]
    assert "pc_success" in (tmp_path / "eval" / "eval_info.json").read_text()
