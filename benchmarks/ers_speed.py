"""The ERS estimator against the brute force, both timed in this one process (issue 16: >= 1000 x).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/ers_speed.py --data outputs/ers_ring/test \
        --model outputs/ers_ring/model_scenes900_trees15_leaf10_map_ring.skops --cache outputs/ers_ring/cache --brute 9 [--cold]

``ers evaluate`` divides the brute-force seconds stored with each label (timed when the label was
made, under whatever shared the cores then) by the estimator's seconds timed now (``ers evaluate
--retime-brute-force N`` re-times N of them in its own run). Here both run in the same process, one
after the other, on the same core: the estimator on every scene of ``--data`` as ``ers evaluate``
times it (features and trees in one call, best of ``--repeats``), and the brute force (``scene_cdgt``
with the cached empty-scene table) on ``--brute`` of them, spread over the obstacle counts. The ratio
uses the one-call time. The two parts timed apart (each best of ``--repeats`` on the same input) are
printed too: they add up to less, because a part repeated on the same input finds the trees' nodes it
walks in the cache, which a new scene's call does not (RESULTS.md, issue 16, 2026-12-24 evening).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from lerobot_lang.ers.cdgt import GraspTable, scene_cdgt
from lerobot_lang.ers.dataset import load_generation_config, load_labels
from lerobot_lang.ers.estimator import ErsEstimator
from lerobot_lang.ers.features import feature_matrix
from lerobot_lang.ers.report import estimate_scene, spread
from lerobot_lang.ers.scene import grid_points


def best_seconds(fn, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def cold_call_seconds(estimator: ErsEstimator, scene, points: np.ndarray, sweep_mb: int = 64) -> float:
    """One estimator call timed right after a ``sweep_mb`` buffer was read and written (caches evicted)."""
    sweep = np.ones(sweep_mb * 2**20 // 8)
    sweep += 1.0
    start = time.perf_counter()
    estimator.estimate(scene, points)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", type=Path, required=True, help="a labelled generation folder (the test scenes)")
    parser.add_argument("--model", type=Path, required=True, help="an `ers train` model (.skops)")
    parser.add_argument("--cache", type=Path, required=True, help="the folder of the empty-scene grasp table")
    parser.add_argument("--brute", type=int, default=9, help="scenes to brute-force again (default 9)")
    parser.add_argument("--repeats", type=int, default=5, help="estimator timings per scene; the best counts")
    parser.add_argument("--cold", action="store_true",
                        help="also time one call per scene right after sweeping a 64 MB buffer through the caches "
                             "(the worst case: nothing of the trees or the code left in them)")
    args = parser.parse_args()
    config, _ = load_generation_config(args.data)
    table = GraspTable.load(args.cache / f"empty_{config.key()}.npz")
    table.config = config
    estimator = ErsEstimator.load(args.model)
    points = grid_points(config.grid_n, config.grid_half)
    labels = load_labels(args.data)
    inner = points if estimator.reachable is None else points[estimator.reachable]  # what estimate() reads
    features_s, trees_s, one_call_s = [], [], []
    for label in labels:
        one_call_s.append(estimate_scene(estimator, label.scene, points, repeats=args.repeats)[1])
        x = feature_matrix(estimator.feature_names, label.scene, inner)
        features_s.append(best_seconds(lambda s=label.scene: feature_matrix(estimator.feature_names, s, inner),
                                       args.repeats))
        trees_s.append(best_seconds(lambda x=x: estimator.predict(x), args.repeats))
    cold_s = [cold_call_seconds(estimator, label.scene, points) for label in labels] if args.cold else []
    chosen = [labels[i] for i in spread(len(labels), args.brute)]  # as ers evaluate --retime-brute-force picks them
    brute_s = [scene_cdgt(label.scene, table).seconds for label in chosen]
    estimate = np.mean(one_call_s)
    print(f"{len(labels)} scenes: estimator {1e3 * estimate:.2f} ms a scene in one call (timed apart: features "
          f"{1e3 * np.mean(features_s):.2f} ms + trees {1e3 * np.mean(trees_s):.2f} ms); brute force "
          f"{np.mean(brute_s):.2f} s a scene ({len(chosen)} scenes, obstacles {[c.n_obstacles for c in chosen]}); "
          f"ratio {np.mean(brute_s) / estimate:.0f} x")
    if cold_s:
        print(f"caches swept before each call: estimator {1e3 * np.mean(cold_s):.2f} ms a scene, "
              f"ratio {np.mean(brute_s) / np.mean(cold_s):.0f} x")


if __name__ == "__main__":
    main()
