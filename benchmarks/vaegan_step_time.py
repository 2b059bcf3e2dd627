"""Seconds per training step of a policy in its CPU preset, in memory (issue 15: the VAE-GAN family's step cost).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/vaegan_step_time.py DS configs/train/vaegan_mdn_tabletop_pick_cpu.yaml \\
        [policy.visual_loss_frames=1 ...] [--batch-size 16] [--repeats 5] [--profile 25]

10 batches of ``--batch-size`` random samples of the dataset (lerobot's reader with the policy's delta
windows) are read once; the policy takes 3 warm-up steps, then passes over the 10 batches
``--repeats`` times (forward, backward, the policy's optimizer preset as lerobot-train builds it: Adam,
fused with ``policy.optimizer_fused=true``), one torch thread; it prints the median and the best
pass's seconds per step and training samples/s. Compare variants (``policy.FIELD=VALUE`` overrides,
or two checkouts through ``PYTHONPATH=<checkout>``, run from outside the repository) back to back
under the same load.
"""

import argparse
import random
import statistics
import time

import torch
from fit_probe import load_config


def main() -> None:
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
    from lerobot.policies import make_pre_post_processors
    from lerobot.policies.factory import make_policy
    from lerobot.utils.collate import lerobot_collate_fn

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("root", help="a dataset the policy can train on")
    parser.add_argument("config", help="a lerobot-train YAML (its policy section)")
    parser.add_argument("overrides", nargs="*", help="policy.FIELD=VALUE")
    parser.add_argument("--batch-size", type=int, default=16)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--compile", action="store_true",
                        help="torch.compile (inductor) each of the policy's child networks in place first")
    parser.add_argument("--channels-last", action="store_true",
                        help="the policy's conv weights in torch.channels_last memory format")
    parser.add_argument("--profile", type=int, default=0, metavar="N",
                        help="after the timing, one more pass under torch.profiler: its N costliest ops by self CPU time")
    args = parser.parse_args()

    torch.set_num_threads(1)
    cfg = load_config(args.config, args.overrides)
    meta = LeRobotDatasetMetadata("local/steps", root=args.root)
    torch.manual_seed(0)
    policy = make_policy(cfg, ds_meta=meta)
    dataset = LeRobotDataset("local/steps", root=args.root, video_backend="pyav",
                             delta_timestamps=resolve_delta_timestamps(cfg, meta))
    pre, _ = make_pre_post_processors(cfg, dataset_stats=meta.stats)
    size = args.batch_size
    samples = [dataset[i] for i in random.Random(0).sample(range(len(dataset)), 10 * size)]
    batches = [pre(lerobot_collate_fn(samples[i * size:(i + 1) * size])) for i in range(10)]
    if args.channels_last:
        policy.to(memory_format=torch.channels_last)  # a conv with channels_last weights runs channels_last
    optimizer = cfg.get_optimizer_preset().build(policy.get_optim_params())  # lerobot-train's (policy.optimizer_fused=...)
    if args.compile:
        for name, child in policy.named_children():
            if any(True for _ in child.parameters()):
                child.compile()
                print(f"compiled {name}")

    def step(batch):
        loss, _ = policy.forward(batch)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    began = time.perf_counter()
    for batch in batches[:3]:
        step(batch)
    print(f"warm-up (3 steps{', compiling' if args.compile else ''}): {time.perf_counter() - began:.1f} s")
    passes = []
    for _ in range(args.repeats):
        began = time.perf_counter()
        for batch in batches:
            step(batch)
        passes.append((time.perf_counter() - began) / len(batches))
    median, best = statistics.median(passes), min(passes)
    print(f"{args.config} {' '.join(args.overrides)} batch {size}: {median:.3f} s/step median, {best:.3f} best; "
          f"{size / median:.0f} samples/s median, {size / best:.0f} best")
    if args.profile:
        with torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) as profiler:
            for batch in batches:
                step(batch)
        print(profiler.key_averages().table(sort_by="self_cpu_time_total", row_limit=args.profile))


if __name__ == "__main__":
    main()
