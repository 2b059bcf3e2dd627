"""The LanguagePolicies checkpoint shipped in the package loads offline and acts.

Unmodified ``lerobot-eval --policy.path=<it>`` runs it offline in ``tests/test_cli_demo.py`` (``make demo``
evaluates it there with lerobot-eval and writes the .rrd of one of its rollouts)."""

from __future__ import annotations

import json

import numpy as np
from safetensors import safe_open

from lerobot_lang.checkpoints import SHIPPED_LP, shipped_metrics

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
