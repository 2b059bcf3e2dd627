"""Seconds per training step of a policy in its CPU preset, in memory (issue 15: the VAE-GAN family's step cost).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/vaegan_step_time.py DS configs/train/vaegan_mdn_tabletop_pick_cpu.yaml \\
        [policy.visual_loss_frames=1 ...]

160 random samples of the dataset (lerobot's reader with the policy's delta windows) are read once;
the policy takes 3 warm-up steps, then 7 timed ones (forward, backward, Adam) on batches of 16, one
torch thread. Compare variants (``policy.FIELD=VALUE`` overrides) back to back under the same load.
"""

import random
import sys
import time

import torch
from fit_probe import load_config


def main() -> None:
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
    from lerobot.policies import make_pre_post_processors
    from lerobot.policies.factory import make_policy
    from lerobot.utils.collate import lerobot_collate_fn

    torch.set_num_threads(1)
    root, config, overrides = sys.argv[1], sys.argv[2], sys.argv[3:]
    cfg = load_config(config, overrides)
    meta = LeRobotDatasetMetadata("local/steps", root=root)
    policy = make_policy(cfg, ds_meta=meta)
    dataset = LeRobotDataset("local/steps", root=root, video_backend="pyav",
                             delta_timestamps=resolve_delta_timestamps(cfg, meta))
    pre, _ = make_pre_post_processors(cfg, dataset_stats=meta.stats)
    samples = [dataset[i] for i in random.Random(0).sample(range(len(dataset)), 160)]
    batches = [pre(lerobot_collate_fn(samples[i * 16:(i + 1) * 16])) for i in range(10)]
    optimizer = torch.optim.Adam(policy.get_optim_params(), lr=1e-3)

    def step(batch):
        loss, _ = policy.forward(batch)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    for batch in batches[:3]:
        step(batch)
    began = time.perf_counter()
    for batch in batches[3:]:
        step(batch)
    print(f"{config} {' '.join(overrides)}: {(time.perf_counter() - began) / 7:.3f} s/step")


if __name__ == "__main__":
    main()
