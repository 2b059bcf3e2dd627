"""How repeatable are the brute-force ERS labels? Re-runs the brute force on stored scenes.

    .venv/bin/python benchmarks/ers_repeatability.py --data outputs/ers/test --scenes 0 4 8

RRT-Connect is randomised and time-limited, so a second brute-force run of the same scene can
label a few grasps differently. The ARE (eq. 3.7) between the stored labels and the re-run is a
floor for what any estimator can reach against these labels. With ``--scene-plan-time`` the re-run
gives RRT-Connect more time per problem than the labels had: the ARE then measures how much the
labels' time limit decides.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

from lerobot_lang.ers.cdgt import GraspTable, scene_cdgt
from lerobot_lang.ers.dataset import load_generation_config, load_labels
from lerobot_lang.ers.evaluate import average_relevant_error, error_types


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--scenes", type=int, nargs="+", required=True)
    parser.add_argument("--cache", type=Path, default=Path("outputs/ers/cache"))
    parser.add_argument("--scene-plan-time", type=float,
                        help="re-run with this RRT-Connect limit per problem (s) instead of the labels' own")
    args = parser.parse_args()
    config, _ = load_generation_config(args.data)
    table_key = config.key()  # scene_plan_time is not part of it
    if args.scene_plan_time is not None:
        config = dataclasses.replace(config, scene_plan_time=args.scene_plan_time)
    table = GraspTable.load(args.cache / f"empty_{table_key}.npz")
    table.config = config
    labels = {lab.index: lab for lab in load_labels(args.data)}
    ares = []
    for i in args.scenes:
        again = scene_cdgt(labels[i].scene, table)
        ares.append(average_relevant_error(labels[i].ers, again.ers))
        print(f"scene {i} ({labels[i].n_obstacles} obstacles): ARE(stored, re-run) {ares[-1]:.4f}, "
              f"{error_types(labels[i].ers, again.ers)}, {again.seconds:.1f} s")
    print(f"mean ARE between two brute-force runs: {np.mean(ares):.4f} over {len(ares)} scenes")


if __name__ == "__main__":
    main()
