"""Draws/s of the fast LP training step at 512 / 1024 / 2048 uniform trajectories, one batch each, with its
sections (draw, encode, losses, backward).  OMP_NUM_THREADS=1 taskset -c 0 .venv/bin/python benchmarks/profile_lp_batch.py DS"""
import sys
import time

import torch

sys.path.insert(0, "benchmarks")
from bench_lp_training import make_policy

torch.set_num_threads(1)
policy, meta = make_policy(__import__("pathlib").Path(sys.argv[1] if len(sys.argv) > 1 else "data/pp60"), 160, 1e-3)
policy.train()
policy.config.trajectory_sampling = "uniform"
for B in (512, 1024, 2048):
    policy.config.trajectory_batch_size = B
    t0 = time.perf_counter(); draw = policy._draw({"episode_index": torch.zeros(8, dtype=torch.long)}); t1 = time.perf_counter()
    lang = policy.model.encode(draw.sentences); t2 = time.perf_counter()
    losses = policy._losses(draw); t3 = time.perf_counter()
    sum(l.mean() for l in losses.values()).backward(); t4 = time.perf_counter()
    print(B, "draw", round(t1-t0,3), "encode", round(t2-t1,3), "losses", round(t3-t2,3), "bwd", round(t4-t3,3), "draws/s", round(B/(t4-t0 - (t2-t1)),1), "mean len", draw.length.float().mean().item())
