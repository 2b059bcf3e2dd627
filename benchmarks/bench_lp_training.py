"""LanguagePolicies training throughput: trajectory draws/s of one training step, today's path beside the fast one.

One core, one process, every arm on the same dataset and seeds, interleaved (arm 1, arm 2, ...,
then again) so that load from other jobs hits every arm alike. A step is what ``lerobot-train``
does per batch minus its data loading: draw the trajectories, LP's five losses, backward, Adam.

Arms: ``reference`` (the plain rollout over the batch's longest trajectory, today's path) or
``fast`` (``rollout_active``: each trajectory's own steps, the context terms once); sampling
``frames`` (each frame lerobot's sampler would draw stands for its trajectory: length-proportional)
or ``uniform`` (LP's: every trajectory equally often); and the batch size. Before timing, the two
paths' losses and gradients are compared on the same batch.

Run:  OMP_NUM_THREADS=1 taskset -c 0 .venv/bin/python benchmarks/bench_lp_training.py --root DS
Prints one JSON line per arm and a summary line.
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from pathlib import Path

import torch


def make_policy(root: Path, max_length: int, lr: float, **overrides):
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
    from lerobot.utils.feature_utils import dataset_to_policy_features

    from lerobot_lang.policies.languagepolicies import (
        LanguagePoliciesConfig,
        LanguagePoliciesPolicy,
    )
    from lerobot_lang.sidecar import repo_id

    meta = LeRobotDatasetMetadata(repo_id(root), root=root)
    config = LanguagePoliciesConfig(device="cpu", max_length=max_length, train_on_subtasks=True, optimizer_lr=lr,
                                    **overrides)
    features = dataset_to_policy_features(meta.features)
    config.input_features = {k: f for k, f in features.items() if k != "action"}
    config.output_features = {"action": features["action"]}
    policy = LanguagePoliciesPolicy(config, dataset_meta=meta)
    return policy, meta


def frame_batch(meta, batch_size: int, generator: torch.Generator) -> dict[str, torch.Tensor]:
    """What lerobot's sampler would hand the policy: ``batch_size`` uniformly drawn frames' indices."""
    index = torch.randint(meta.total_frames, (batch_size,), generator=generator)
    starts = torch.tensor(meta.episodes["dataset_from_index"])
    episode = torch.searchsorted(starts, index, right=True) - 1
    return {"episode_index": episode, "index": index}


def compare_paths(policy, meta) -> dict[str, float]:
    """Max |difference| of the five losses and of every gradient, reference vs fast, on one batch."""
    torch.manual_seed(0)
    draw = policy._draw(frame_batch(meta, 64, torch.Generator().manual_seed(0)))
    out = {}
    grads = []
    for reference in (True, False):
        policy.zero_grad()
        torch.manual_seed(1)  # the duration head's dropout draws the same mask on both paths
        losses = policy._losses(draw, reference=reference)
        sum(loss.mean() for loss in losses.values()).backward()
        out[reference] = {k: v.detach() for k, v in losses.items()}
        grads.append([p.grad.clone() for p in policy.parameters() if p.grad is not None])
    diff = {f"{k}_loss": float((out[True][k] - out[False][k]).abs().max()) for k in out[True]}
    diff["gradients"] = max(float((a - b).abs().max()) for a, b in zip(*grads, strict=True))
    return diff


def time_arm(policy, meta, optimizer, reference: bool, sampling: str, batch_size: int, seconds: float,
             generator: torch.Generator) -> tuple[int, float]:
    """(trajectories drawn, seconds) of training steps run for about ``seconds``."""
    policy.config.trajectory_sampling = sampling
    policy.config.trajectory_batch_size = batch_size
    draws, started = 0, time.perf_counter()
    while time.perf_counter() - started < seconds:
        batch = frame_batch(meta, batch_size, generator)
        draw = policy._draw(batch)
        losses = policy._losses(draw, reference=reference)
        c = policy.config
        total = (c.attention_loss_weight * losses["attention"] + c.trajectory_loss_weight * losses["trajectory"]
                 + c.phase_loss_weight * losses["phase"] + c.weight_smoothness_loss_weight * losses["weight"]
                 + c.dt_loss_weight * losses["dt"]).mean()
        optimizer.zero_grad()
        total.backward()
        optimizer.step()
        draws += len(draw.length)
    return draws, time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", type=Path, required=True, help="a pick_pour dataset built by lerobot-lang build sim")
    parser.add_argument("--max-length", type=int, default=160)
    parser.add_argument("--batch-sizes", default="64,256,512")
    parser.add_argument("--seconds", type=float, default=15.0, help="timed seconds per arm and round")
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(1)
    policy, meta = make_policy(args.root, args.max_length, 1e-3)
    policy.train()
    print(json.dumps({"equality_max_abs_diff": compare_paths(policy, meta)}), flush=True)
    optimizer = torch.optim.Adam(policy.parameters(), lr=1e-3)
    arms = [("reference", "frames", 64)] + [
        (path, sampling, int(b)) for path, sampling, b in itertools.product(
            ("reference", "fast"), ("frames", "uniform"), args.batch_sizes.split(","))
        if (path, sampling, int(b)) != ("reference", "frames", 64)]
    totals = {arm: [0, 0.0] for arm in arms}
    generator = torch.Generator().manual_seed(0)
    for _ in range(args.rounds):
        for arm in arms:
            draws, seconds = time_arm(policy, meta, optimizer, arm[0] == "reference", arm[1], arm[2], args.seconds,
                                      generator)
            totals[arm][0] += draws
            totals[arm][1] += seconds
    base = totals[arms[0]][0] / totals[arms[0]][1]
    for (path, sampling, batch), (draws, seconds) in totals.items():
        rate = draws / seconds
        print(json.dumps({"path": path, "sampling": sampling, "batch": batch, "draws_per_s": round(rate, 1),
                          "vs_today": round(rate / base, 2), "draws": draws, "seconds": round(seconds, 1)}), flush=True)


if __name__ == "__main__":
    main()
