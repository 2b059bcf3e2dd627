"""Pick the trees' smallest leaf for the ERS estimator on a validation split of the TRAINING scenes.

    .venv/bin/python benchmarks/ers_leaf_size.py --data outputs/ers/train --validation-from 72

Trains 200 bagged trees on scenes with index < --validation-from and prints the mean ARE (eq. 3.7)
on the others for each --leaf value. The test scenes are not touched.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from lerobot_lang.ers.dataset import load_generation_config, load_labels
from lerobot_lang.ers.estimator import ErsEstimator
from lerobot_lang.ers.evaluate import average_relevant_error
from lerobot_lang.ers.features import scene_features
from lerobot_lang.ers.scene import grid_points


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--validation-from", type=int, required=True)
    parser.add_argument("--leaf", type=int, nargs="+", default=[1, 3, 10, 30])
    args = parser.parse_args()
    config, _ = load_generation_config(args.data)
    points = grid_points(config.grid_n, config.grid_half)
    labels = load_labels(args.data)
    train = [lab for lab in labels if lab.index < args.validation_from]
    val = [lab for lab in labels if lab.index >= args.validation_from]
    x = np.vstack([scene_features(lab.scene, points) for lab in train])
    y = np.concatenate([lab.ers for lab in train])
    val_x = [scene_features(lab.scene, points) for lab in val]
    for leaf in args.leaf:
        model = ErsEstimator(train[0].max_empty_cdgt, min_samples_leaf=leaf).fit(x, y)
        are = np.mean([average_relevant_error(lab.ers, model.predict(f)) for lab, f in zip(val, val_x, strict=True)])
        print(f"min_samples_leaf={leaf}: validation ARE {are:.4f} ({len(train)} train / {len(val)} validation scenes)")


if __name__ == "__main__":
    main()
