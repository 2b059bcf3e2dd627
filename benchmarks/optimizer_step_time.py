"""Milliseconds per optimizer step of each policy type's CPU preset: torch's per-tensor Adam loop
(lerobot's ``adam`` / ``adamw``) against the fused kernel (our ``fused_adam`` / ``fused_adamw``), issue 15.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/optimizer_step_time.py --root DS [--asor-root DS_ASOR]

Each policy is built from ``configs/train/<type>_tabletop_pick_cpu.yaml`` on the dataset's features,
its trainable parameters get random gradients, and each optimizer takes 3 warm-up steps and 20 timed
ones (one torch thread), the two back to back in the same process.
"""

from __future__ import annotations

import argparse
import time

import torch
from fit_probe import load_config

PRESETS = {"fcvn": "fcvn", "rvlnbert": "rvlnbert", "vaegan_mdn": "vaegan_mdn", "tfa": "tfa", "asor_ia": "asor_ia",
           "asor_ea": "asor_ea"}


def step_ms(params: list[torch.nn.Parameter], fused: bool, adamw: bool) -> float:
    optimizer = (torch.optim.AdamW if adamw else torch.optim.Adam)(params, lr=1e-4, fused=fused)
    for _ in range(3):
        optimizer.step()
    start = time.perf_counter()
    for _ in range(20):
        optimizer.step()
    return (time.perf_counter() - start) / 20 * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", required=True, help="a 64x64 `build sim --task pick` dataset")
    parser.add_argument("--asor-root", default=None, help="its `augment asor-clutter` copy (for asor_ia / asor_ea)")
    args = parser.parse_args()
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
    from lerobot.policies.factory import make_policy

    import lerobot_policy_lang  # noqa: F401  (registers the policy types)

    torch.set_num_threads(1)
    print("| type (CPU preset) | parameters | tensors | loop ms | fused ms |\n|---|---:|---:|---:|---:|")
    for kind, preset in PRESETS.items():
        root = args.asor_root if kind.startswith("asor") else args.root
        if root is None:
            continue
        cfg = load_config(f"configs/train/{preset}_tabletop_pick_cpu.yaml", [])
        policy = make_policy(cfg, ds_meta=LeRobotDatasetMetadata("local/optimizer", root=root))
        params = [p for p in policy.get_optim_params() if p.requires_grad] if hasattr(policy, "get_optim_params") \
            else [p for p in policy.parameters() if p.requires_grad]
        params = [p for p in params if isinstance(p, torch.nn.Parameter)]
        for p in params:
            p.grad = torch.randn_like(p)
        adamw = kind == "rvlnbert"
        loop, fused = step_ms(params, False, adamw), step_ms(params, True, adamw)
        print(f"| {kind} | {sum(p.numel() for p in params):,} | {len(params)} | {loop:.2f} | {fused:.2f} |", flush=True)


if __name__ == "__main__":
    main()
