"""The five hand-crafted features of each grid point (seed 001, ch. 3, Fig. 3.4 and eq. 3.5).

All distances are in the table plane (m), to an obstacle's footprint rectangle:

* L1: distance from the base position p to the closest obstacle;
* L2: distance from p to the target (the cup, at the origin);
* theta: angle (rad, in [0, pi]) at p between the direction to the closest obstacle point and the
  direction to the target;
* L3: width of the widest obstacle-free rectangle running from p to the target, centred on the
  segment between them (capped at MAX_WIDTH when nothing limits it);
* FF: the force field of eq. 3.5, sum_i Volume(o_i) / Distance(p, o_i)^2, with the distance to the
  obstacle's centre floored at FF_MIN_DISTANCE so that a point on an obstacle stays finite.

Optionally a sixth column, ERS_empty: the obstacle-free ERS of the point, which the seed says is
computed once and "the robot can store this map, and recall it" (ch. 3). Our base keeps its yaw,
so that map is not a function of L2 alone (the arm is not symmetric about its base axis).
"""

from __future__ import annotations

import numpy as np

from lerobot_lang.ers.scene import ErsScene

FEATURES = ("L1", "L2", "theta", "L3", "FF")
EMPTY_ERS = "ERS_empty"
FEATURE_SETS = (FEATURES, (*FEATURES, EMPTY_ERS))
NO_OBSTACLE_DISTANCE = 3.0  # m, L1 when a scene has no obstacle
MAX_WIDTH = 3.0  # m, L3 when nothing limits the path
FF_MIN_DISTANCE = 0.05  # m


def closest_points(points: np.ndarray, polygons: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each convex polygon (n, m, 2) and point (k, 2): the closest polygon point (n, k, 2) and the
    distance (n, k); a point inside a polygon is its own closest point, at distance 0."""
    a = polygons[:, :, None, :]  # (n, m, 1, 2)
    ab = np.roll(polygons, -1, axis=1)[:, :, None, :] - a
    rel = points[None, None] - a  # (n, m, k, 2)
    t = np.clip((rel * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
    q = a + t[..., None] * ab
    d = np.linalg.norm(points[None, None] - q, axis=-1)  # (n, m, k)
    edge = np.argmin(d, axis=1)
    n_idx, k_idx = np.meshgrid(np.arange(len(polygons)), np.arange(len(points)), indexing="ij")
    closest, distance = q[n_idx, edge, k_idx], d[n_idx, edge, k_idx]
    inside = np.all(ab[..., 0] * rel[..., 1] - ab[..., 1] * rel[..., 0] >= 0, axis=1)  # counter-clockwise
    closest[inside] = np.broadcast_to(points, closest.shape)[inside]
    return closest, np.where(inside, 0.0, distance)


def path_half_width_limits(points: np.ndarray, target: np.ndarray, polygons: np.ndarray) -> np.ndarray:
    """For each point p (k, 2): the largest half-width h such that the rectangle from p to ``target``
    ({along in [0, |target - p|], |across| < h}) misses every convex polygon (n, m, 2); inf if none limits it.

    A polygon clipped to the rectangle's length is convex; its vertices are the polygon's corners
    inside the slab 0 <= along <= length plus the edges' crossings of the slab's two lines. Its
    limit is 0 if those vertices lie on both sides of the centre line, else their smallest |across|:
    the smallest of them when all are above the line, minus the largest when all are below.
    """
    axis = target - points
    length = np.linalg.norm(axis, axis=1)
    u = axis / np.where(length > 0, length, 1.0)[:, None]
    rel = polygons[None] - points[:, None, None]  # (k, n, m, 2)
    along = rel[..., 0] * u[:, None, None, 0] + rel[..., 1] * u[:, None, None, 1]
    across = rel[..., 1] * u[:, None, None, 0] - rel[..., 0] * u[:, None, None, 1]  # along the normal (-u_y, u_x)
    length = length[:, None, None]
    in_slab = (along >= 0) & (along <= length)
    highest = np.where(in_slab, across, -np.inf).max(axis=2)  # (k, n) over the clipped polygon's vertices
    lowest = np.where(in_slab, across, np.inf).min(axis=2)
    a1, c1 = np.roll(along, -1, axis=2), np.roll(across, -1, axis=2)
    step = a1 - along
    moving = step != 0
    safe_step = np.where(moving, step, 1.0)
    for line in (0.0, length):
        t = (line - along) / safe_step
        crossing = across + t * (c1 - across)
        hit = moving & (t >= 0) & (t <= 1)
        highest = np.maximum(highest, np.where(hit, crossing, -np.inf).max(axis=2))
        lowest = np.minimum(lowest, np.where(hit, crossing, np.inf).min(axis=2))
    crosses = (highest >= 0) & (lowest <= 0)
    smallest = np.where(lowest > 0, lowest, -highest)  # inf when the polygon misses the slab
    return np.min(np.where(crosses, 0.0, smallest), axis=1)


def scene_features(scene: ErsScene, points: np.ndarray) -> np.ndarray:
    """The (len(points), 5) feature matrix, columns in FEATURES order."""
    points = np.asarray(points, dtype=np.float64)
    target = np.zeros(2)
    l2 = np.linalg.norm(points - target, axis=1)
    if not scene.obstacles:
        k = len(points)
        return np.stack([np.full(k, NO_OBSTACLE_DISTANCE), l2, np.zeros(k), np.full(k, MAX_WIDTH), np.zeros(k)], axis=1)
    polygons = np.stack([o.corners() for o in scene.obstacles])
    closest, distances = closest_points(points, polygons)
    nearest = np.argmin(distances, axis=0)
    every = np.arange(len(points))
    l1 = distances[nearest, every]
    theta = _angle(closest[nearest, every] - points, target - points)
    l3 = np.minimum(2 * path_half_width_limits(points, target, polygons), MAX_WIDTH)
    centres = polygons.mean(axis=1)
    volumes = np.array([o.volume for o in scene.obstacles])
    centre_d = np.maximum(np.linalg.norm(points[:, None] - centres[None], axis=2), FF_MIN_DISTANCE)
    ff = (volumes[None] / centre_d**2).sum(axis=1)  # eq. 3.5
    return np.stack([l1, l2, theta, l3, ff], axis=1)


def _angle(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Angle between row vectors (0 where either is zero)."""
    nu, nv = np.linalg.norm(u, axis=1), np.linalg.norm(v, axis=1)
    ok = (nu > 0) & (nv > 0)
    cos = np.where(ok, np.einsum("ij,ij->i", u, v) / np.where(ok, nu * nv, 1.0), 1.0)
    return np.arccos(np.clip(cos, -1.0, 1.0))


def feature_matrix(names: tuple[str, ...], scene: ErsScene, points: np.ndarray,
                   empty_ers: np.ndarray | None = None) -> np.ndarray:
    """The estimator's input: the five features, plus ERS_empty when ``names`` asks for it."""
    if tuple(names) not in FEATURE_SETS:
        raise ValueError(f"unknown feature set {names}")
    five = scene_features(scene, points)
    if EMPTY_ERS not in names:
        return five
    if empty_ers is None or len(empty_ers) != len(points):
        raise ValueError("the ERS_empty feature needs the empty-scene ERS of every grid point")
    return np.column_stack([five, empty_ers])
