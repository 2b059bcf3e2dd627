"""Run a trained policy over a recorded episode (open loop on the recorded observations) for rerun.

Each frame's ``observation.state``, ``observation.objects`` and sentence go through the checkpoint's
own pre/post-processors and ``select_action``, exactly as lerobot-eval feeds it. From the
LanguagePolicies policy we also read its attention over the detection rows and its phase.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class Replay:
    actions: np.ndarray  # (T, 7) predicted next joints, unnormalised
    attention: np.ndarray | None  # (T, 6)
    phase: np.ndarray | None  # (T,)


def replay_policy(policy_path: Path, root: Path, episode_index: int, repo_id: str) -> Replay:
    import torch
    from lerobot.configs import PreTrainedConfig
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.policies.factory import get_policy_class, make_pre_post_processors
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    config = PreTrainedConfig.from_pretrained(policy_path, cli_overrides=["--device=cpu"])
    policy = get_policy_class(config.type).from_pretrained(policy_path, config=config).eval()
    pre, post = make_pre_post_processors(config, pretrained_path=str(policy_path))
    ds = LeRobotDataset(repo_id, root=root, episodes=[episode_index], video_backend="pyav")
    columns = ds.hf_dataset.with_format(None)
    sentences = _sentences_per_frame(root, episode_index, len(columns))
    policy.reset()
    actions, attention, phase = [], [], []
    with torch.inference_mode():
        for t, row in enumerate(columns):
            obs = {k: torch.tensor(np.asarray(row[k], dtype=np.float32))[None] for k in row
                   if k.startswith("observation.") and "images" not in k}
            obs["task"] = [sentences[t]]
            action = post(policy.select_action(pre(obs)))
            actions.append(np.asarray(action[0], dtype=np.float32))
            if getattr(policy, "last_attention", None) is not None:
                attention.append(policy.last_attention[0].numpy())
            if getattr(policy, "last_phase", None) is not None:
                phase.append(float(policy.last_phase[0]))
    return Replay(np.stack(actions), np.stack(attention) if attention else None, np.array(phase) if phase else None)


def _sentences_per_frame(root: Path, episode_index: int, length: int) -> list[str]:
    """The command in force at each frame: the task, then each interjection from its frame on."""
    from lerobot_lang.viz.rerun_episode import episode_entry

    entry = episode_entry(Path(root), episode_index) or {}
    sentences = [entry.get("task", "")] * length
    for event in entry.get("interjections", []):
        sentences[event["frame"]:] = [event["text"]] * (length - event["frame"])
    return sentences
