"""How fast a policy fits its training frames, in memory (issue 15, item 1: memorise-and-replay).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/fit_probe.py --root DS --config configs/train/X.yaml \\
        --seconds 300 [--set policy.optimizer_lr=0.001 ...]

Every training sample of the dataset (lerobot's own reader, with the policy's delta windows) is read
once and kept; the policy then trains on random batches of them with its own optimizer preset, without
lerobot-train's loader in the way, and every ``--report-every`` seconds prints the loss and the first
command's error in radians over *all* frames (teacher-forced, eval mode): the number a policy must
bring far below one step of the demo (≈ 0.023 rad) to replay it closed loop. Variants of one policy are
compared by running this with different ``--set`` overrides on the same dataset and budget. The
first-command error is FCVN's ``training_chunk`` or the VAE-GAN family's last-frame mode command.
"""

from __future__ import annotations

import argparse
import json
import random
import time

import numpy as np
import torch
import yaml


def load_config(path: str, overrides: list[str]):
    """The policy config of a lerobot-train YAML, with ``policy.x=value`` overrides (YAML-typed)."""
    from lerobot.configs import PreTrainedConfig
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    with open(path) as handle:
        raw = yaml.safe_load(handle)["policy"]
    for item in overrides:
        key, value = item.split("=", 1)
        raw[key.removeprefix("policy.")] = yaml.safe_load(value)
    kind = raw.pop("type")
    return PreTrainedConfig.get_choice_class(kind)(**raw)


def first_commands(policy, batch: dict) -> tuple[torch.Tensor, torch.Tensor]:
    """(predicted, demo) first command (B, A) of each sample, teacher-forced in eval mode: FCVN's
    ``training_chunk``; the VAE-GAN family's LSTM-MDN on the window's mean latents (the last frame's
    mode command, as ``select_action`` takes it), rvlnbert's action head on the window's last state token."""
    from lerobot.utils.constants import ACTION, OBS_STATE

    if hasattr(policy, "training_chunk"):
        target = batch[ACTION][:, 0] if batch[ACTION].ndim == 3 else batch[ACTION]
        return policy.training_chunk(batch)[0][:, 0], target
    size, steps = batch[OBS_STATE].shape[0], policy._sequence_length(batch)
    mu, _, task = vaegan_latents(policy, batch)
    command = vaegan_first_command(policy, batch, mu, task)
    return command, batch[ACTION].reshape(size, -1, policy.config.action_dim)[:, steps - 1]


def vaegan_latents(policy, batch: dict) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(mu_z, log sigma_z) of every frame of the batch's windows (N, d_z), and the task one-hot (B, .)."""
    _, task = policy._task(batch)
    steps = policy._sequence_length(batch)
    mu, log_sigma = policy.encode(policy._network_frames(batch[policy.config.camera_key]), task.repeat_interleave(steps, 0))
    return mu, log_sigma, task


def vaegan_first_command(policy, batch: dict, latents: torch.Tensor, task: torch.Tensor) -> torch.Tensor:
    """The VAE-GAN family's first command (B, A) of each window with the motor on ``latents`` (N, d_z)."""
    from lerobot.utils.constants import OBS_STATE

    from lerobot_lang.policies.common.vaegan.losses import mdn_mode

    size, steps = batch[OBS_STATE].shape[0], policy._sequence_length(batch)
    state = batch[OBS_STATE].reshape(size, steps, -1)
    logit_pi, means, _, _ = policy.motor(policy._motor_inputs(latents.reshape(size, steps, -1), task, state))
    command = mdn_mode(logit_pi[:, -1], policy._command_means(means[:, -1:], state[:, -1:])[:, 0])
    return command[:, : policy.config.action_dim]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", required=True)
    parser.add_argument("--config", required=True, help="a lerobot-train YAML (its policy section is used)")
    parser.add_argument("--set", action="append", default=[], help="policy.FIELD=VALUE override (repeatable)")
    parser.add_argument("--seconds", type=float, default=300)
    parser.add_argument("--report-every", type=float, default=60)
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument("--seed", type=int, default=1000)
    args = parser.parse_args()

    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
    from lerobot.policies import make_pre_post_processors
    from lerobot.policies.factory import make_policy
    from lerobot.utils.collate import lerobot_collate_fn
    from lerobot.utils.constants import ACTION

    torch.manual_seed(args.seed)
    random.seed(args.seed)
    cfg = load_config(args.config, args.set)
    meta = LeRobotDatasetMetadata("local/probe", root=args.root)
    policy = make_policy(cfg, ds_meta=meta)
    dataset = LeRobotDataset("local/probe", root=args.root, video_backend="pyav",
                             delta_timestamps=resolve_delta_timestamps(cfg, meta))
    samples = [dataset[i] for i in range(len(dataset))]
    pre, _ = make_pre_post_processors(cfg, dataset_stats=meta.stats)
    preset = cfg.get_optimizer_preset()
    optimizer = preset.build(policy.get_optim_params())
    stats = meta.stats[ACTION]
    half_span = torch.tensor((np.asarray(stats["max"]) - np.asarray(stats["min"])) / 2, dtype=torch.float32)

    def first_command_rad() -> float:
        """Mean |predicted - demo| of the first command over every frame, arm joints (not the gripper), rad."""
        policy.eval()
        errors = []
        with torch.no_grad():
            for start in range(0, len(samples), 64):
                batch = pre(lerobot_collate_fn(samples[start:start + 64]))
                prediction, target = first_commands(policy, batch)
                errors.append(((prediction - target).abs() * half_span)[:, :6])
        policy.train()
        return torch.cat(errors).mean().item()

    began, last_report, steps, losses = time.monotonic(), time.monotonic(), 0, []
    policy.train()
    rows = []
    while True:
        batch = pre(lerobot_collate_fn(random.sample(samples, args.batch_size)))
        loss, _ = policy.forward(batch)
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), preset.grad_clip_norm)
        optimizer.step()
        steps += 1
        losses.append(loss.item())
        now = time.monotonic()
        if now - last_report >= args.report_every or now - began >= args.seconds:
            row = {"s": round(now - began), "steps": steps, "loss": float(np.mean(losses[-50:])),
                   "first_command_rad": round(first_command_rad(), 5)}
            rows.append(row)
            print(json.dumps(row), flush=True)
            last_report = time.monotonic()
            if now - began >= args.seconds:
                break
    print(json.dumps({"config": args.config, "set": args.set, "frames": len(samples), "rows": rows}))


if __name__ == "__main__":
    main()
