"""In-process training-step speed of one policy configuration (a quick probe for choosing CPU presets).

Real batches from a dataset (read once, through lerobot's delta timestamps and collate), then
``--steps`` timed updates (``forward``, ``backward``, Adam step) on one thread. The table for
RESULTS comes from ``bench_train_samples.py`` (whole ``lerobot-train`` runs); this probe only ranks
settings quickly.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/probe_policy_speed.py ROOT TYPE [key=value ...] [--batch 16]
"""

from __future__ import annotations

import argparse
import ast
import json
import time

import torch


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("root")
    parser.add_argument("type")
    parser.add_argument("overrides", nargs="*")
    parser.add_argument("--batch", type=int, default=16)
    parser.add_argument("--steps", type=int, default=10)
    args = parser.parse_args()
    torch.set_num_threads(1)
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
    from lerobot.policies.factory import (
        make_policy,
        make_policy_config,
        make_pre_post_processors,
    )
    from lerobot.utils.collate import lerobot_collate_fn

    import lerobot_policy_lang  # noqa: F401
    from lerobot_lang import frame_cache

    overrides = {}
    for item in args.overrides:
        key, value = item.split("=", 1)
        try:
            overrides[key] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            overrides[key] = value
    meta = LeRobotDatasetMetadata("local/probe", root=args.root)
    cfg = make_policy_config(args.type, device="cpu", push_to_hub=False, **overrides)
    policy = make_policy(cfg, ds_meta=meta)
    pre, _ = make_pre_post_processors(cfg, dataset_stats=meta.stats)
    frame_cache.install()
    ds = LeRobotDataset("local/probe", root=args.root, video_backend=frame_cache.BACKEND,
                        delta_timestamps=resolve_delta_timestamps(cfg, meta))
    loader = torch.utils.data.DataLoader(ds, batch_size=args.batch, shuffle=True, collate_fn=lerobot_collate_fn)
    batches = []
    for batch in loader:
        batches.append(pre(batch))
        if len(batches) == 3:
            break
    optimizer = torch.optim.Adam(policy.parameters(), lr=1e-4)
    policy.train()

    def step(b):
        loss, _ = policy.forward(b)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    step(batches[0])
    started = time.perf_counter()
    for i in range(args.steps):
        step(batches[i % len(batches)])
    seconds = (time.perf_counter() - started) / args.steps
    params = sum(p.numel() for p in policy.parameters())
    print(json.dumps({"type": args.type, "overrides": overrides, "batch": args.batch, "ms_per_step": round(seconds * 1e3, 1),
                      "samples_per_s": round(args.batch / seconds, 1), "params": params}))


if __name__ == "__main__":
    main()
