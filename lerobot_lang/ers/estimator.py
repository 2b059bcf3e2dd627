"""The ERS estimator: 200 bagged CART regression trees on the five features (seed 001, ch. 3).

"We use the CART algorithm to create 200 regression decision trees ... [and] the bootstrap
aggregating ("bagging") method to predict the value of the ERS": scikit-learn's BaggingRegressor
over DecisionTreeRegressor (CART). Brute-force ERS values are multiples of 1 / max CDGT(p, {}), so
an average of trees below ``zero_below_steps`` (default 0.5) of that step is reported as 0 (our
choice: it keeps the estimate from being a small positive number where every brute-force
neighbour is 0, which would be a Type 3 error; 0 reports the raw average). ``reachable`` (ours):
the grid points where some training scene has ERS > 0 (the obstacle-free ring: clutter only removes
grasps, so a point with no feasible grasp in the empty scene has none in any scene, and the brute
force skips it too); :meth:`estimate` computes features and trees on those points alone and reports
0 elsewhere. Saved with skops; loading accepts only the types listed in TRUSTED_TYPES.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from lerobot_lang.errors import InputError
from lerobot_lang.ers.features import FEATURE_SETS, FEATURES, feature_matrix

N_TREES = 200
# skops refuses every type it does not know to be safe; a bagged tree model only adds sklearn's Tree.
TRUSTED_TYPES = frozenset({"sklearn.tree._tree.Tree"})


class UntrustedModelError(InputError):
    """A model file holds types outside TRUSTED_TYPES."""


class ErsEstimator:
    """Bagged regression trees mapping FEATURES to ERS in [0, 1]."""

    def __init__(self, max_empty_cdgt: int, n_trees: int = N_TREES, seed: int = 0, n_jobs: int = 1,
                 min_samples_leaf: int = 1, feature_names: tuple[str, ...] = FEATURES, model=None):
        from sklearn.ensemble import BaggingRegressor
        from sklearn.tree import DecisionTreeRegressor

        self.max_empty_cdgt = int(max_empty_cdgt)
        tree = DecisionTreeRegressor(min_samples_leaf=min_samples_leaf)  # 1: fully grown CART trees
        self.model = model or BaggingRegressor(tree, n_estimators=n_trees, random_state=seed, n_jobs=n_jobs)
        self.n_train = 0
        self.feature_names = tuple(feature_names)
        self.zero_below_steps = 0.5
        self.reachable: np.ndarray | None = None  # bool per grid point; None: every point

    @property
    def zero_below(self) -> float:
        return self.zero_below_steps / max(1, self.max_empty_cdgt)

    def fit(self, features: np.ndarray, ers: np.ndarray) -> ErsEstimator:
        self.model.fit(np.asarray(features, dtype=np.float64), np.asarray(ers, dtype=np.float64))
        self.n_train = len(features)
        return self

    def fit_ring(self, features: np.ndarray, ers: np.ndarray, n_points: int) -> ErsEstimator:
        """Fit on the grid points where some scene's ERS > 0 (``features`` / ``ers``: scene-major, ``n_points``
        rows a scene), and keep that mask as :attr:`reachable`."""
        ers = np.asarray(ers, dtype=np.float64)
        if len(ers) % n_points:
            raise ValueError(f"{len(ers)} samples are not whole scenes of {n_points} grid points")
        self.reachable = (ers.reshape(-1, n_points) > 0).any(axis=0)
        rows = np.tile(self.reachable, len(ers) // n_points)
        return self.fit(np.asarray(features)[rows], ers[rows])

    def estimate(self, scene, points: np.ndarray, empty_ers: np.ndarray | None = None) -> np.ndarray:
        """ERS_est at every grid point of a scene: features and trees at the :attr:`reachable` points, 0 elsewhere."""
        if self.reachable is None:
            return self.predict(feature_matrix(self.feature_names, scene, points, empty_ers))
        if len(self.reachable) != len(points):
            raise ValueError(f"the model knows a grid of {len(self.reachable)} points, not {len(points)}")
        out = np.zeros(len(points))
        inner = None if empty_ers is None else empty_ers[self.reachable]
        out[self.reachable] = self.predict(feature_matrix(self.feature_names, scene, points[self.reachable], inner))
        return out

    def predict(self, features: np.ndarray) -> np.ndarray:
        est = np.clip(self.bagged_mean(features), 0.0, 1.0)
        return np.where(est < self.zero_below, 0.0, est)

    def bagged_mean(self, features: np.ndarray) -> np.ndarray:
        """The BaggingRegressor's prediction (the trees' mean), walking each fitted tree directly.

        ``BaggingRegressor.predict`` validates the input and dispatches through joblib once per
        call and every tree once more; for one scene (400 points) that overhead is most of the time.
        """
        x = np.ascontiguousarray(features, dtype=np.float32)
        every = np.arange(x.shape[1])
        total = np.zeros(len(x))
        for tree, columns in zip(self.model.estimators_, self.model.estimators_features_, strict=True):
            rows = x if np.array_equal(columns, every) else np.ascontiguousarray(x[:, columns])  # bagging keeps all
            total += tree.tree_.predict(rows)[:, 0]  # (n, 1): one output
        return total / len(self.model.estimators_)

    def save(self, path) -> Path:
        import skops.io as sio

        from lerobot_lang.ers.io import atomic_write_bytes

        self.model.n_jobs = 1
        payload = {"model": self.model, "max_empty_cdgt": self.max_empty_cdgt, "n_train": self.n_train,
                   "features": list(self.feature_names),
                   "reachable": None if self.reachable is None else [int(i) for i in np.flatnonzero(self.reachable)],
                   "grid_points": None if self.reachable is None else len(self.reachable)}
        return atomic_write_bytes(path, sio.dumps(payload))

    @staticmethod
    def load(path) -> ErsEstimator:
        """Load a model saved by :meth:`save`, refusing files with types outside TRUSTED_TYPES."""
        import skops.io as sio

        data = Path(path).read_bytes()
        try:
            untrusted = set(sio.get_untrusted_types(data=data))
        except (zipfile.BadZipFile, KeyError, ValueError) as error:  # what skops raises on files it did not write
            raise ValueError(f"{path}: not a skops model file ({error})") from error
        if untrusted - TRUSTED_TYPES:
            raise UntrustedModelError(f"{path}: refusing untrusted types {sorted(untrusted - TRUSTED_TYPES)}")
        payload = sio.loads(data, trusted=sorted(untrusted))
        names = tuple(payload.get("features") or ())
        if names not in FEATURE_SETS:
            raise ValueError(f"{path}: features {list(names)} are not one of {[list(f) for f in FEATURE_SETS]}")
        out = ErsEstimator(payload["max_empty_cdgt"], feature_names=names, model=payload["model"])
        out.n_train = int(payload["n_train"])
        if payload.get("reachable") is not None:  # models saved before 2026-12-24 evening: every point
            out.reachable = np.zeros(int(payload["grid_points"]), dtype=bool)
            out.reachable[np.asarray(payload["reachable"], dtype=np.intp)] = True
        return out
