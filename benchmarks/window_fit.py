"""Teacher-forced first-command error of checkpoints on their training windows (issue 15, memorise).

    .venv/bin/python benchmarks/window_fit.py --root DS CKPT [CKPT ...]

Every frame of DS, with the checkpoint's delta windows, through its saved preprocessor; the error is
``fit_probe.first_commands`` (the VAE-GAN family: the last window frame's mode command on mu_z, eval
mode; FCVN: ``training_chunk``) in radians over the 6 arm joints. Beside ``next_command_error.py``
(the same through ``select_action``) it separates fitting from inference.
"""

import argparse
import json

import numpy as np
import torch
from fcvn_val_loss import load_checkpoint
from fit_probe import first_commands


def window_fit(ckpt: str, root: str) -> float:
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
    from lerobot.utils.collate import lerobot_collate_fn
    from lerobot.utils.constants import ACTION

    meta = LeRobotDatasetMetadata("local/fit", root=root)
    policy, pre, _ = load_checkpoint(ckpt, dataset_meta=meta)
    dataset = LeRobotDataset("local/fit", root=root, video_backend="pyav",
                             delta_timestamps=resolve_delta_timestamps(policy.config, meta))
    stats = meta.stats[ACTION]
    half_span = torch.tensor((np.asarray(stats["max"]) - np.asarray(stats["min"])) / 2, dtype=torch.float32)
    errors = []
    with torch.no_grad():
        for start in range(0, len(dataset), 64):
            batch = pre(lerobot_collate_fn([dataset[i] for i in range(start, min(start + 64, len(dataset)))]))
            prediction, target = first_commands(policy, batch)
            errors.append(((prediction - target).abs() * half_span)[:, :6])
    return torch.cat(errors).mean().item()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoints", nargs="+")
    parser.add_argument("--root", required=True)
    args = parser.parse_args()
    torch.set_num_threads(1)
    for ckpt in args.checkpoints:
        print(json.dumps({"checkpoint": ckpt, "first_command_rad": round(window_fit(ckpt, args.root), 4)}), flush=True)


if __name__ == "__main__":
    main()
