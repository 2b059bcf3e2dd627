"""Path fidelity: nDTW and SDTW (Ilharco et al. 2019, as in Recurrent VLN-BERT; seed-systems-facts §5.2).

``DTW(Q, R)`` is the minimum, over monotone warpings, of the summed Euclidean distances between
matched points of the query path Q and the reference path R (computed by dtaidistance with
``inner_dist="euclidean"``; its default, squared Euclidean with a final square root, is a
different quantity). Then

    nDTW = exp(−DTW(Q, R) / (|R| · d_th))        SDTW = success · nDTW

where |R| is the number of reference points. Paths are (T, D) arrays of any dimension: end-effector
positions in metres (the default threshold's unit) or, with a matching ``d_th``, joint angles.

VLN uses d_th = 3 m, its success radius in buildings of rooms a few metres across.
:data:`DEFAULT_D_TH` rescales it to our tabletop: objects stand at least 0.25 m apart (LP's scene
rule), so an end effector within 0.1 m of a reference that ends on an object is still at least
0.15 m from every other object. LP's own mean TCP–target error (Dst, 4.85 cm) along a
whole path gives nDTW ≈ exp(−0.485) ≈ 0.62; a path off by d_th everywhere scores exp(−1) ≈ 0.37.
"""

from __future__ import annotations

import math

import numpy as np
from dtaidistance import dtw_ndim

DEFAULT_D_TH = 0.1  # m


def _path(points, name: str) -> np.ndarray:
    array = np.asarray(points, dtype=np.float64)
    if array.ndim == 1:
        array = array[:, None]
    if array.ndim != 2 or len(array) == 0:
        raise ValueError(f"{name} must be a non-empty (T, D) path, got shape {array.shape}")
    return np.ascontiguousarray(array)


def dtw_distance(query, reference) -> float:
    """DTW with Euclidean point cost: the smallest sum of matched-point distances."""
    q, r = _path(query, "query"), _path(reference, "reference")
    if q.shape[1] != r.shape[1]:
        raise ValueError(f"query has {q.shape[1]} dimensions, reference {r.shape[1]}")
    return float(dtw_ndim.distance(q, r, inner_dist="euclidean", use_c=True))


def ndtw(query, reference, d_th: float = DEFAULT_D_TH) -> float:
    """Normalised DTW in (0, 1]: 1 for a path that matches the reference point for point."""
    return math.exp(-dtw_distance(query, reference) / (len(_path(reference, "reference")) * d_th))


def sdtw(query, reference, success: bool | None = None, d_th: float = DEFAULT_D_TH) -> float:
    """Success-weighted nDTW: nDTW if the episode succeeded, else 0.

    ``success`` is the task's own criterion (e.g. the env's ``is_success``); if None, Ilharco's
    navigation criterion is used: the query ends within ``d_th`` of the reference's end (in a straight
    line here; VLN measures it along its navigation graph)."""
    if success is None:
        end_gap = np.linalg.norm(_path(query, "query")[-1] - _path(reference, "reference")[-1])
        success = bool(end_gap <= d_th)
    return ndtw(query, reference, d_th) if success else 0.0
