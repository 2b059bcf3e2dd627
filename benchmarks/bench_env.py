"""lang_tabletop speed: control steps/s with one 128x128 camera, next to physics-only steps/s.

Run on one core:  taskset -c 0 .venv/bin/python benchmarks/bench_env.py [--steps 600]
Prints one JSON line with the rates and where a control step's time goes.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from lerobot_lang.envs import LangTabletopEnv
from lerobot_lang.envs.expert import ExpertController
from lerobot_lang.envs.sim import SUBSTEPS


def expert_actions(task: str, seed: int, n: int) -> list[np.ndarray]:
    """A realistic action stream: the scripted expert's, replayed so that planning is not timed."""
    env = LangTabletopEnv(task, terminate_on_success=False)
    env.reset(seed=seed)
    expert, actions = ExpertController(env), []
    while len(actions) < n and not expert.done:
        a = expert.act()[0]
        env.step(a)
        actions.append(a)
    env.close()
    return (actions * (n // len(actions) + 1))[:n]


def timed(fn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--task", default="pick_pour")
    args = parser.parse_args()
    actions = expert_actions(args.task, 0, args.steps)
    env = LangTabletopEnv(args.task, camera_size=(128, 128), terminate_on_success=False)

    env.reset(seed=0)
    it = iter(actions)
    t_env = timed(lambda: env.step(next(it)), args.steps)

    env.reset(seed=0)
    it = iter(actions)
    t_phys = timed(lambda: env.sim.step(next(it)), args.steps)
    t_rgb = timed(lambda: env.sim.render("top"), args.steps)
    t_det = timed(lambda: env.sim.detections("top"), args.steps)
    env.close()
    result = {
        "task": args.task,
        "steps": args.steps,
        "env_steps_per_s": round(args.steps / t_env, 1),
        "physics_only_steps_per_s": round(args.steps / t_phys, 1),
        "ms_per_step": {
            "total": round(1e3 * t_env / args.steps, 3),
            f"physics_{SUBSTEPS}_substeps": round(1e3 * t_phys / args.steps, 3),
            "rgb_render_128": round(1e3 * t_rgb / args.steps, 3),
            "segmentation_render_and_boxes": round(1e3 * t_det / args.steps, 3),
        },
    }
    result["ms_per_step"]["other"] = round(result["ms_per_step"]["total"] - sum(
        v for k, v in result["ms_per_step"].items() if k != "total"), 3)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
