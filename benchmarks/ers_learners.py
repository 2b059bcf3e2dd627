"""Issue 16, the ERS row: is the estimator's ARE the learner's or the features'? Fits several regressors
on the same brute-force labels and features and scores each on the same test scenes (ARE, eq. 3.7,
with the estimator's zero-below rule), per obstacle count.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/ers_learners.py --train outputs/ers_ring/train \
        --test outputs/ers_ring/test --cache outputs/ers_ring/cache

Rows: the shipped bagged CART trees (25, leaf 20) with the five features and with ERS_empty as a
sixth; the median instead of the mean of those trees; leaves of 5 / 50 / 100 / 200; scikit-learn's
histogram gradient boosting with squared and absolute error.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from sklearn.ensemble import BaggingRegressor, HistGradientBoostingRegressor
from sklearn.tree import DecisionTreeRegressor

from lerobot_lang.ers.dataset import (
    cached_empty_ers,
    load_generation_config,
    load_labels,
)
from lerobot_lang.ers.evaluate import average_relevant_error
from lerobot_lang.ers.features import EMPTY_ERS, FEATURES, feature_matrix
from lerobot_lang.ers.scene import grid_points


def load(folder: Path, cache: Path):
    """(scenes, points, 6) features with ERS_empty last, (scenes, points) labels, obstacle counts, max CDGT."""
    config, _ = load_generation_config(folder)
    points, empty = grid_points(config.grid_n, config.grid_half), cached_empty_ers(config, cache)
    labels = load_labels(folder)
    x = np.array([feature_matrix((*FEATURES, EMPTY_ERS), label.scene, points, empty) for label in labels])
    return x, np.array([label.ers for label in labels]), np.array([label.n_obstacles for label in labels]), labels[0].max_empty_cdgt


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--train", type=Path, required=True)
    parser.add_argument("--test", type=Path, required=True)
    parser.add_argument("--cache", type=Path, required=True, help="the generation's empty-scene cache (ERS_empty)")
    args = parser.parse_args()
    x_train, y_train, _, max_cdgt = load(args.train, args.cache)
    x_test, y_test, n_test, _ = load(args.test, args.cache)
    zero_below = 0.5 / max_cdgt
    x5, x6, y = x_train[..., :5].reshape(-1, 5), x_train.reshape(-1, 6), y_train.reshape(-1)

    def score(label: str, predict, columns: int = 5) -> None:
        ares = []
        for x, actual in zip(x_test, y_test, strict=True):
            est = np.clip(predict(x[:, :columns]), 0.0, 1.0)
            ares.append(average_relevant_error(actual, np.where(est < zero_below, 0.0, est)))
        ares = np.array(ares)
        by = " ".join(f"{ares[n_test == n].mean():.3f}" for n in sorted(set(n_test)))
        print(f"| {label} | {ares.mean():.4f} | {by} |", flush=True)

    def bagged(leaf: int, x: np.ndarray):
        return BaggingRegressor(DecisionTreeRegressor(min_samples_leaf=leaf), n_estimators=25, random_state=0).fit(x, y)

    print(f"{len(x_train)} training scenes, {len(x_test)} test scenes\n")
    print("| learner | ARE | by obstacle count |\n|---|---:|---|")
    shipped = bagged(20, x5)
    score("bagged CART, 25 trees, leaf 20 (shipped)", shipped.predict)
    score("  + ERS_empty", bagged(20, x6).predict, columns=6)
    score("  median of the 25 trees", lambda x: np.median([t.predict(x) for t in shipped.estimators_], axis=0))
    for leaf in (5, 50, 100, 200):
        score(f"bagged CART, 25 trees, leaf {leaf}", bagged(leaf, x5).predict)
    for loss in ("squared_error", "absolute_error"):
        score(f"gradient boosting ({loss}, 300 iterations)",
              HistGradientBoostingRegressor(loss=loss, max_iter=300, random_state=0).fit(x5, y).predict)


if __name__ == "__main__":
    main()
