"""Run a trained policy over a recorded episode (open loop on the recorded observations) for rerun.

Each frame's observations (a dataset episode's ``observation.state`` and ``observation.objects``,
or a bench rollout's camera frames too) and sentence go through the checkpoint's own
pre/post-processors and ``select_action``, exactly as lerobot-eval feeds it. From the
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
    """The policy over a dataset episode's recorded state, detections and command (no camera frames)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset(repo_id, root=root, episodes=[episode_index], video_backend="pyav")
    columns = ds.hf_dataset.with_format(None)
    observations = {k: np.stack([np.asarray(v, dtype=np.float32) for v in columns[k]]) for k in columns.column_names
                    if k.startswith("observation.") and "images" not in k}
    return replay_observations(policy_path, observations, _sentences_per_frame(root, episode_index, len(columns)))


def load_policy(policy_path: Path) -> tuple:
    """(policy, preprocessor, postprocessor) of a checkpoint, on the CPU, as lerobot-eval builds them."""
    from lerobot.configs import PreTrainedConfig
    from lerobot.policies.factory import get_policy_class, make_pre_post_processors
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    config = PreTrainedConfig.from_pretrained(policy_path, cli_overrides=["--device=cpu"])
    policy = get_policy_class(config.type).from_pretrained(policy_path, config=config).eval()
    pre, post = make_pre_post_processors(config, pretrained_path=str(policy_path))
    return policy, pre, post


def replay_observations(policy_path: Path | None, observations: dict[str, np.ndarray], sentences: list[str],
                        loaded: tuple | None = None) -> Replay:
    """The policy over per-frame observations (``(T, ...)`` arrays keyed as lerobot features; camera
    frames ``(T, H, W, 3)`` uint8) and the command in force at each frame; ``loaded`` is a
    :func:`load_policy` result to reuse (then ``policy_path`` is not read)."""
    import torch

    policy, pre, post = loaded or load_policy(policy_path)
    policy.reset()
    actions, attention, phase = [], [], []
    with torch.inference_mode():
        for t, sentence in enumerate(sentences):
            obs = {k: as_policy_tensor(k, v[t]) for k, v in observations.items()}
            obs["task"] = [sentence]
            action = post(policy.select_action(pre(obs)))
            actions.append(np.asarray(action[0], dtype=np.float32))
            if getattr(policy, "last_attention", None) is not None:
                attention.append(policy.last_attention[0].numpy())
            if getattr(policy, "last_phase", None) is not None:
                phase.append(float(policy.last_phase[0]))
    return Replay(np.stack(actions), np.stack(attention) if attention else None, np.array(phase) if phase else None)


def as_policy_tensor(key: str, value: np.ndarray):
    """One frame's value as lerobot-eval hands it to the preprocessor (images: float CHW in [0, 1])."""
    import torch

    if "images" in key:
        return torch.from_numpy(np.ascontiguousarray(value)).permute(2, 0, 1)[None].float() / 255.0
    return torch.tensor(np.asarray(value, dtype=np.float32))[None]


def _sentences_per_frame(root: Path, episode_index: int, length: int) -> list[str]:
    """The command in force at each frame: the task, then each interjection from its frame on."""
    from lerobot_lang.sidecar import episode_entry

    entry = episode_entry(Path(root), episode_index) or {}
    sentences = [entry.get("task", "")] * length
    for event in entry.get("interjections", []):
        sentences[event["frame"]:] = [event["text"]] * (length - event["frame"])
    return sentences
