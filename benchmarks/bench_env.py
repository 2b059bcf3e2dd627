"""lang_tabletop speed: control steps/s with one 128x128 camera and with none, and where a step's time goes.

Run on one core:  taskset -c 0 .venv/bin/python benchmarks/bench_env.py [--task pick_pour] [--seeds 0 1 2 3]
Replays each seed's scripted-expert episode (planned beforehand, so planning is not timed) and prints
one JSON line: the env's steps/s with the camera and without (``cameras=()``: no RGB render), physics-only
steps/s, and per step the time of the physics, the RGB render, the detection boxes (``detections()``:
geometric, rendering the boxes it cannot settle), the rest (the env's bookkeeping), next to today's
segmentation-render boxes on the same frames, and the share of frames whose boxes needed a render.
"""

from __future__ import annotations

import argparse
import json
import time

import mujoco
import numpy as np

from lerobot_lang.envs import LangTabletopEnv
from lerobot_lang.envs.expert import ExpertController
from lerobot_lang.envs.sim import SUBSTEPS

CAMERA_SIZE = (128, 128)


def expert_actions(task: str, seed: int) -> list[np.ndarray]:
    """A realistic action stream: the scripted expert's whole episode on the scene of ``seed``."""
    env = LangTabletopEnv(task, camera_size=CAMERA_SIZE, cameras=(), terminate_on_success=False)
    env.reset(seed=seed)
    expert, actions = ExpertController(env), []
    while not expert.done:
        actions.append(expert.act()[0])
        env.step(actions[-1])
    env.close()
    return actions


def env_seconds(task: str, episodes: dict[int, list[np.ndarray]], cameras: tuple[str, ...]) -> float:
    """Seconds of ``env.step`` over every episode's actions."""
    env = LangTabletopEnv(task, camera_size=CAMERA_SIZE, cameras=cameras, terminate_on_success=False)
    total = 0.0
    for seed, actions in episodes.items():
        env.reset(seed=seed)
        t0 = time.perf_counter()
        for a in actions:
            env.step(a)
        total += time.perf_counter() - t0
    env.close()
    return total


def breakdown(task: str, episodes: dict[int, list[np.ndarray]]) -> tuple[dict[str, float], int]:
    """Seconds of physics, RGB render, boxes and segmentation-render boxes over all frames; frames that fell back.

    Physics is timed while stepping (the poses are kept); each other part in a pass of its own over
    the kept poses, so that the parts do not evict each other from the caches."""
    env = LangTabletopEnv(task, camera_size=CAMERA_SIZE, terminate_on_success=False)
    seconds, fallbacks = dict.fromkeys(("physics", "rgb", "boxes", "segmentation"), 0.0), 0
    for seed, actions in episodes.items():
        env.reset(seed=seed)
        sim, poses = env.sim, []
        for a in actions:
            t0 = time.perf_counter()
            sim.step(a)
            seconds["physics"] += time.perf_counter() - t0
            poses.append((sim.data.qpos.copy(), sim.data.mocap_pos.copy()))
        passes = {"rgb": lambda sim=sim: sim.render("top"), "boxes": lambda sim=sim: sim.detections("top"),
                  "segmentation": lambda sim=sim: sim.detections("top", method="segmentation")}
        for name, call in passes.items():
            for qpos, mocap in poses:
                sim.data.qpos[:], sim.data.mocap_pos[:] = qpos, mocap
                mujoco.mj_forward(sim.model, sim.data)
                t0 = time.perf_counter()
                call()
                seconds[name] += time.perf_counter() - t0
                fallbacks += name == "boxes" and sim.geometric_detections("top") is None
    env.close()
    return seconds, fallbacks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="pick_pour")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    args = parser.parse_args()
    episodes = {seed: expert_actions(args.task, seed) for seed in args.seeds}
    steps = sum(len(a) for a in episodes.values())
    t_env = env_seconds(args.task, episodes, ("top",))
    t_no_camera = env_seconds(args.task, episodes, ())
    seconds, fallbacks = breakdown(args.task, episodes)
    ms = {name: round(1e3 * t / steps, 3) for name, t in seconds.items()}
    total = 1e3 * t_env / steps
    print(json.dumps({
        "task": args.task,
        "seeds": args.seeds,
        "steps": steps,
        "env_steps_per_s": round(steps / t_env, 1),
        "env_steps_per_s_no_camera": round(steps / t_no_camera, 1),
        "physics_only_steps_per_s": round(steps / seconds["physics"], 1),
        "ms_per_step": {
            "total": round(total, 3),
            f"physics_{SUBSTEPS}_substeps": ms["physics"],
            "rgb_render_128": ms["rgb"],
            "boxes_geometric": ms["boxes"],
            "other": round(total - ms["physics"] - ms["rgb"] - ms["boxes"], 3),
            "total_no_camera": round(1e3 * t_no_camera / steps, 3),
            "boxes_segmentation_render": ms["segmentation"],
        },
        "boxes_fallback_share": round(fallbacks / steps, 3),
    }))


if __name__ == "__main__":
    main()
