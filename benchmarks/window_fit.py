"""Teacher-forced first-command error of checkpoints on their training windows (issue 15, memorise).

    .venv/bin/python benchmarks/window_fit.py --root DS CKPT [CKPT ...]

Every frame of DS, with the checkpoint's delta windows, through its saved preprocessor; the error is
``fit_probe.first_commands`` (the VAE-GAN family: the last window frame's mode command on mu_z, eval
mode; FCVN: ``training_chunk``) in radians over the 6 arm joints. Beside ``next_command_error.py``
(the same through ``select_action``) it separates fitting from inference.

For the VAE-GAN family it also reports how noisy the latent the motor network trains on is
(``config.motor_latent="sample"``: z = mu + sigma * eps): ``latent_snr``, the spread of mu_z over the
dataset's frames (standard deviation per dimension) over the encoder's mean sigma_z, averaged over
the dimensions, and the first-command error when the motor reads a sampled z instead of mu_z.
"""

import argparse
import json

import numpy as np
import torch
from fcvn_val_loss import load_checkpoint
from fit_probe import first_commands, vaegan_first_command, vaegan_latents


def window_fit(ckpt: str, root: str) -> dict:
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
    from lerobot.utils.collate import lerobot_collate_fn
    from lerobot.utils.constants import ACTION

    from lerobot_lang.policies.common.vaegan.losses import sample_latent

    meta = LeRobotDatasetMetadata("local/fit", root=root)
    policy, pre, _ = load_checkpoint(ckpt, dataset_meta=meta)
    dataset = LeRobotDataset("local/fit", root=root, video_backend="pyav",
                             delta_timestamps=resolve_delta_timestamps(policy.config, meta))
    stats = meta.stats[ACTION]
    half_span = torch.tensor((np.asarray(stats["max"]) - np.asarray(stats["min"])) / 2, dtype=torch.float32)
    vaegan = hasattr(policy, "motor")
    errors, sampled_errors, mus, sigmas = [], [], [], []
    torch.manual_seed(0)
    with torch.no_grad():
        for start in range(0, len(dataset), 64):
            batch = pre(lerobot_collate_fn([dataset[i] for i in range(start, min(start + 64, len(dataset)))]))
            prediction, target = first_commands(policy, batch)
            errors.append(((prediction - target).abs() * half_span)[:, :6])
            if vaegan:
                mu, log_sigma, task = vaegan_latents(policy, batch)
                sampled = vaegan_first_command(policy, batch, sample_latent(mu, log_sigma), task)
                sampled_errors.append(((sampled - target).abs() * half_span)[:, :6])
                mus.append(mu)
                sigmas.append(log_sigma.exp())
    out = {"first_command_rad": round(torch.cat(errors).mean().item(), 4)}
    if vaegan:
        mu, sigma = torch.cat(mus), torch.cat(sigmas)
        out.update({"first_command_rad_sampled_z": round(torch.cat(sampled_errors).mean().item(), 4),
                    "latent_snr": round((mu.std(0) / sigma.mean(0)).mean().item(), 3),
                    "mu_std": round(mu.std(0).mean().item(), 3), "sigma_mean": round(sigma.mean().item(), 3)})
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoints", nargs="+")
    parser.add_argument("--root", required=True)
    args = parser.parse_args()
    torch.set_num_threads(1)
    for ckpt in args.checkpoints:
        print(json.dumps({"checkpoint": ckpt, **window_fit(ckpt, args.root)}), flush=True)


if __name__ == "__main__":
    main()
