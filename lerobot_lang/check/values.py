"""``values``: no NaN/inf in any float feature; every value of the data features (not lerobot's index
columns) within the ``min``/``max`` of ``meta/stats.json`` (out-of-range values mean stale or wrong statistics).
"""

from __future__ import annotations

import numpy as np

from lerobot_lang.check import lerobot_compat
from lerobot_lang.check.data import DataFile, Dataset, is_list, storage
from lerobot_lang.check.report import ERROR, Collector


def check(ds: Dataset, out: Collector) -> None:
    """NaN/inf in float features, and values outside the stats' min/max."""
    default_features = lerobot_compat.default_feature_keys()
    for data in ds.files:
        for key, spec in ds.info.features.items():
            if spec["dtype"] in ("video", "image", "language", "string") or key not in data.table.column_names:
                continue
            values = _numeric_rows(data.table.column(key), len(data.episode_index))
            if values is None:
                continue  # a shape problem, reported by the schema check
            if np.issubdtype(values.dtype, np.floating):
                bad_rows = ~np.isfinite(values).all(axis=1)
                for row in _first_row_per_episode(bad_rows, data.episode_index):
                    out.add("values", ERROR, data.relpath, key, f"NaN or inf at frame {data.frame_index[row]} "
                            f"({int(bad_rows.sum())} bad rows in this file)", episode=int(data.episode_index[row]),
                            kind="nonfinite")
            # Not lerobot's bookkeeping columns (index, episode_index, ...): aggregate_datasets keeps
            # their per-shard stats (episode_index max 299 in a merged 600-episode build), and no
            # policy normalises with them.
            stats = ds.stats
            if key not in default_features and key in stats and "min" in stats[key] and "max" in stats[key]:
                _check_range(data, key, tuple(spec["shape"]), values, stats[key], out)


def _numeric_rows(column, n_rows: int) -> np.ndarray | None:
    """The column as a (rows, values per row) array, or None if it is not rectangular."""
    array = storage(column.combine_chunks())
    while is_list(array.type):
        array = array.flatten()
    flat = array.to_numpy(zero_copy_only=False)
    if n_rows == 0 or flat.size % n_rows or flat.dtype == object:
        return None
    return flat.reshape(n_rows, -1)


def _check_range(data: DataFile, key: str, shape, values: np.ndarray, stats: dict, out: Collector) -> None:
    """Values within the stats' min/max (lerobot reduces stats of (N, K) features to (K,): broadcast)."""
    try:
        low, high = (np.broadcast_to(np.asarray(stats[k], dtype=np.float64), shape).reshape(-1) for k in ("min", "max"))
    except ValueError:
        out.add("values", ERROR, "meta/stats.json", f"{key}.min/max",
                f"has shape {np.shape(stats['min'])}, which does not fit the feature's shape {list(shape)}")
        return
    if low.size != values.shape[1]:
        return  # a shape problem, reported by the schema check
    tol = 1e-6 * np.maximum(1.0, np.maximum(np.abs(low), np.abs(high)))
    with np.errstate(invalid="ignore"):
        outside = (values < low - tol) | (values > high + tol)
    bad_rows = outside.any(axis=1)
    for row in _first_row_per_episode(bad_rows, data.episode_index):
        dim = int(np.flatnonzero(outside[row])[0])
        out.add("values", ERROR, data.relpath, key,
                f"value {values[row, dim]:.6g} (flat dimension {dim}) at frame {data.frame_index[row]} is outside "
                f"meta/stats.json [{low[dim]:.6g}, {high[dim]:.6g}] ({int(bad_rows.sum())} rows out of range "
                "in this file)", episode=int(data.episode_index[row]), kind="range")


def _first_row_per_episode(bad_rows: np.ndarray, episode_index: np.ndarray) -> list[int]:
    rows = np.flatnonzero(bad_rows)
    _, first = np.unique(episode_index[rows], return_index=True)
    return [int(rows[i]) for i in first]
