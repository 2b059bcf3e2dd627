"""LanguagePolicies ``select_action`` latency with K MC-dropout samples: the vectorised pass next to a
naive loop over the K samples (one duration-head + motor call each), in one run on one core.

    taskset -c 0 .venv/bin/python benchmarks/bench_lp_latency.py [--mc-samples 250] [--steps 200] [--policy CKPT]

Prints one JSON line with p50 / p95 per control step (ms) and the speed-up.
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
from lerobot_lang.policies.languagepolicies.configuration_languagepolicies import (
    LanguagePoliciesConfig,
)
from lerobot_lang.policies.languagepolicies.modeling_languagepolicies import (
    LanguagePoliciesPolicy,
    mc_step_loop,
)

SCENE = torch.tensor([[21, 0.4, 0.1, 0.5, 0.2], [23, 0.4, 0.7, 0.5, 0.8], [2, 0.7, 0.4, 0.9, 0.6]] + [[0] * 5] * 3,
                     dtype=torch.float32)


def time_steps(policy, steps: int) -> np.ndarray:
    policy.reset()
    obs = {OBS_STATE: torch.zeros(1, 7), OBS_OBJECTS: SCENE.reshape(1, -1).clone(), "task": ["pick up the red cup"]}
    times = []
    for _ in range(steps):
        t0 = time.perf_counter()
        policy.select_action(obs)
        times.append(time.perf_counter() - t0)
    return np.array(times[5:]) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--mc-samples", type=int, default=250)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--policy", help="a pretrained_model folder (default: a freshly initialised LP)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.policy:
        policy = LanguagePoliciesPolicy.from_pretrained(args.policy)
        policy.config.mc_samples = args.mc_samples
    else:
        config = LanguagePoliciesConfig(
            device="cpu", mc_samples=args.mc_samples,
            input_features={OBS_STATE: PolicyFeature(FeatureType.STATE, (7,)), OBS_OBJECTS: PolicyFeature(FeatureType.STATE, OBJECTS_SHAPE)},
            output_features={ACTION: PolicyFeature(FeatureType.ACTION, (7,))})
        policy = LanguagePoliciesPolicy(config)
    policy.eval()
    vectorised = time_steps(policy, args.steps)
    policy._mc_step = lambda context, h: mc_step_loop(policy, context, h)
    naive = time_steps(policy, max(20, args.steps // 5))
    print(json.dumps({
        "mc_samples": args.mc_samples,
        "vectorised_ms": {"p50": round(float(np.percentile(vectorised, 50)), 3), "p95": round(float(np.percentile(vectorised, 95)), 3)},
        "naive_loop_ms": {"p50": round(float(np.percentile(naive, 50)), 3), "p95": round(float(np.percentile(naive, 95)), 3)},
        "speedup_p50": round(float(np.percentile(naive, 50) / np.percentile(vectorised, 50)), 1),
    }))


if __name__ == "__main__":
    main()
