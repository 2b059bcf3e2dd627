"""``select_action`` latency of FCVN and rvlnbert on one CPU core, against a 20 Hz loop (50 ms per step).

    taskset -c 0 .venv/bin/python benchmarks/bench_fcvn_rvlnbert_latency.py [--steps 200] [--camera 128]

Freshly initialised policies at their default sizes (FCVN: the paper's dense layers, ResNet-18 at
``image_size`` 64 (the results runs') and 128 (the default), both conditionings; rvlnbert: d_model 64, 2 + 2 layers, 6 object + 4 patch tokens),
plus FCVN at the paper's 224x224 input for reference. One camera frame of ``--camera`` pixels per step,
batch 1, ``torch.set_num_threads(1)``; the first 5 steps are dropped. Prints one JSON line per
policy with wall-clock and process-CPU p50 / p95 (ms) and whether the wall-clock p95 fits 50 ms.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_lang.policies.common.constants import OBJECTS_SHAPE, OBS_OBJECTS
from lerobot_lang.policies.fcvn import FCVNConfig, FCVNPolicy
from lerobot_lang.policies.rvlnbert import RVLNBertConfig, RVLNBertPolicy

CAMERA = "observation.images.top"
BUDGET_MS = 50.0  # 20 Hz
SCENE = torch.tensor([[21, 0.4, 0.1, 0.5, 0.2], [23, 0.4, 0.7, 0.5, 0.8], [2, 0.7, 0.4, 0.9, 0.6]] + [[0] * 5] * 3,
                     dtype=torch.float32)


def features(camera: int) -> tuple[dict, dict]:
    inputs = {OBS_STATE: PolicyFeature(FeatureType.STATE, (7,)), OBS_OBJECTS: PolicyFeature(FeatureType.STATE, OBJECTS_SHAPE),
              CAMERA: PolicyFeature(FeatureType.VISUAL, (3, camera, camera))}
    return inputs, {ACTION: PolicyFeature(FeatureType.ACTION, (7,))}


def time_steps(policy, camera: int, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Wall-clock and process-CPU milliseconds per call (the CPU time excludes waiting for a shared core)."""
    policy.reset()
    times, cpu = [], []
    for _ in range(steps):
        obs = {CAMERA: torch.rand(1, 3, camera, camera), OBS_STATE: torch.zeros(1, 7), OBS_OBJECTS: SCENE.reshape(1, -1).clone(),
               "task": ["pick up the red cup"]}
        start, start_cpu = time.perf_counter(), time.process_time()
        policy.select_action(obs)
        times.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return np.array(times[5:]) * 1e3, np.array(cpu[5:]) * 1e3


def policies(camera: int):
    inputs, outputs = features(camera)
    for conditioning in ("attention", "language"):
        for image_size in (64, 128):  # 64: the results runs' input (`--policy.image_size=64`); 128: the default
            config = FCVNConfig(input_features=inputs, output_features=outputs, device="cpu", conditioning=conditioning,
                                image_size=image_size)
            yield f"fcvn[{conditioning}, {config.image_size}px]", FCVNPolicy(config), camera
    inputs224, outputs224 = features(224)
    paper = FCVNConfig(input_features=inputs224, output_features=outputs224, device="cpu", image_size=224)
    yield "fcvn[attention, 224px, paper]", FCVNPolicy(paper), 224
    yield "rvlnbert[default]", RVLNBertPolicy(RVLNBertConfig(input_features=inputs, output_features=outputs,
                                                             device="cpu")), camera


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=200, help="select_action calls per policy (default 200)")
    parser.add_argument("--camera", type=int, default=128, help="camera frame side in pixels (the env's default 128)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    for name, policy, camera in policies(args.camera):
        wall, cpu = time_steps(policy.eval(), camera, args.steps)
        p95 = float(np.percentile(wall, 95))
        print(json.dumps({"policy": name, "camera_px": camera, "steps": len(wall),
                          "wall_ms": {"p50": round(float(np.percentile(wall, 50)), 2), "p95": round(p95, 2)},
                          "cpu_ms": {"p50": round(float(np.percentile(cpu, 50)), 2),
                                     "p95": round(float(np.percentile(cpu, 95)), 2)},
                          "fits_20hz": p95 <= BUDGET_MS}), flush=True)


if __name__ == "__main__":
    main()
