"""Pick the trees' smallest leaf (and their number) for the ERS estimator on a validation split of
the TRAINING scenes.

    .venv/bin/python benchmarks/ers_leaf_size.py --data outputs/ers/train --validation-from 72 [--trees 200 50]

Trains bagged trees on scenes with index < --validation-from and prints, for each --leaf and --trees
value, the mean ARE (eq. 3.7) on the others and the estimator's time per scene (features + trees,
best of 3, the mean over the validation scenes). The test scenes are not touched.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from lerobot_lang.ers.dataset import load_generation_config, load_labels
from lerobot_lang.ers.estimator import ErsEstimator
from lerobot_lang.ers.evaluate import average_relevant_error
from lerobot_lang.ers.features import scene_features
from lerobot_lang.ers.report import estimate_scene
from lerobot_lang.ers.scene import grid_points


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--validation-from", type=int, required=True)
    parser.add_argument("--leaf", type=int, nargs="+", default=[1, 3, 10, 30])
    parser.add_argument("--trees", type=int, nargs="+", default=[200], help="numbers of trees (default 200, the seed's)")
    args = parser.parse_args()
    config, _ = load_generation_config(args.data)
    points = grid_points(config.grid_n, config.grid_half)
    labels = load_labels(args.data)
    train = [lab for lab in labels if lab.index < args.validation_from]
    val = [lab for lab in labels if lab.index >= args.validation_from]
    x = np.vstack([scene_features(lab.scene, points) for lab in train])
    y = np.concatenate([lab.ers for lab in train])
    val_x = [scene_features(lab.scene, points) for lab in val]
    for trees in args.trees:
        for leaf in args.leaf:
            model = ErsEstimator(train[0].max_empty_cdgt, n_trees=trees, min_samples_leaf=leaf).fit(x, y)
            are = np.mean([average_relevant_error(lab.ers, model.predict(f)) for lab, f in zip(val, val_x, strict=True)])
            seconds = np.mean([estimate_scene(model, lab.scene, points)[1] for lab in val])
            print(f"trees={trees} min_samples_leaf={leaf}: validation ARE {are:.4f}, estimator {1e3 * seconds:.2f} "
                  f"ms/scene ({len(train)} train / {len(val)} validation scenes)", flush=True)


if __name__ == "__main__":
    main()
