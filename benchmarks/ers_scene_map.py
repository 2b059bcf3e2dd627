"""Issue 16, the ERS row: which parts of the scene map (ours, ``lerobot_lang.ers.features.SCENE_MAP``)
move the estimator's ARE, beside the seed's five features, on the same labels and test scenes.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/ers_scene_map.py --train outputs/ers_ring/train \
        --test outputs/ers_ring/test [--train-scenes 300 600] [--leaf 20 5] [--trees 25]

Rows, each the bagged CART trees (``ErsEstimator``) on the first N training scenes: the seed's five;
+ the 8 approach clearances; + the polar heights round the cup; + the heights round the base (the
whole map); each with every leaf size asked for. Prints ARE (eq. 3.7, with the estimator's
zero-below rule) overall and per obstacle count, and the features' milliseconds per scene.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from lerobot_lang.ers.dataset import load_generation_config, load_labels
from lerobot_lang.ers.estimator import ErsEstimator
from lerobot_lang.ers.evaluate import average_relevant_error
from lerobot_lang.ers.features import FEATURES, SCENE_MAP, feature_matrix
from lerobot_lang.ers.scene import grid_points

ALL = (*FEATURES, *SCENE_MAP)
PARTS = {  # columns of ALL each row keeps
    "the seed's five": len(FEATURES),
    "+ 8 approach clearances": len(FEATURES) + sum(n.startswith("clearance") for n in SCENE_MAP),
    "+ heights round the cup (16 azimuths x 4 bands)": len(FEATURES) + sum(not n.startswith("base") for n in SCENE_MAP),
    "+ heights round the base (8 azimuths x 3 distances): the whole map": len(ALL),
}


def load(folder: Path):
    """(scenes, points, features) with every column of ALL, (scenes, points) labels, obstacle counts, max CDGT."""
    config, _ = load_generation_config(folder)
    points = grid_points(config.grid_n, config.grid_half)
    labels = load_labels(folder)
    x = np.array([feature_matrix(ALL, label.scene, points) for label in labels])
    return x, np.array([label.ers for label in labels]), np.array([label.n_obstacles for label in labels]), labels, points


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--train", type=Path, required=True, help="an `ers generate` folder of training scenes")
    parser.add_argument("--test", type=Path, required=True, help="an `ers generate` folder of test scenes")
    parser.add_argument("--train-scenes", type=int, nargs="+", default=[300], help="the first N training scenes")
    parser.add_argument("--leaf", type=int, nargs="+", default=[20, 5], help="min_samples_leaf of the trees")
    parser.add_argument("--trees", type=int, default=25)
    args = parser.parse_args()
    x_train, y_train, _, train_labels, _ = load(args.train)
    x_test, y_test, n_test, test_labels, points = load(args.test)
    print(f"{len(train_labels)} training scenes available, {len(test_labels)} test scenes, {args.trees} trees\n")
    print("| features | training scenes | leaf | ARE | by obstacle count 1-9 |\n|---|---:|---:|---:|---|")
    for scenes in args.train_scenes:
        if scenes > len(train_labels):
            raise SystemExit(f"--train-scenes {scenes}: {args.train} holds {len(train_labels)}")
        for label, columns in PARTS.items():
            for leaf in args.leaf:
                x = x_train[:scenes, :, :columns].reshape(-1, columns)
                model = ErsEstimator(train_labels[0].max_empty_cdgt, n_trees=args.trees, min_samples_leaf=leaf,
                                     feature_names=ALL).fit(x, y_train[:scenes].reshape(-1))
                ares = np.array([average_relevant_error(actual, model.predict(features[:, :columns]))
                                 for features, actual in zip(x_test, y_test, strict=True)])
                by = " ".join(f"{ares[n_test == n].mean():.3f}" for n in sorted(set(n_test)))
                print(f"| {label} | {scenes} | {leaf} | {ares.mean():.4f} | {by} |", flush=True)
    for names in (FEATURES, ALL):
        best = np.inf
        for _ in range(5):
            start = time.perf_counter()
            for label in test_labels:
                feature_matrix(names, label.scene, points)
            best = min(best, (time.perf_counter() - start) / len(test_labels))
        print(f"\nfeatures {'five' if names == FEATURES else 'five + map'}: {1e3 * best:.2f} ms a scene (best of 5)")


if __name__ == "__main__":
    main()
