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


def nearest_obstacle_points(points: np.ndarray, polygons: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each point (k, 2): the closest point of the nearest of the convex polygons (n, m, 2), and its
    distance (k,); a point inside a polygon is its own closest point, at distance 0.

    One pass over all n * m edges at once (squared distances; one square root per point): the
    estimator's features are most of its time (issue 16), and this was a (n, m, k) pass per polygon.
    """
    n, m, _ = polygons.shape
    a = polygons.reshape(n * m, 2)  # each edge's start
    ab = np.roll(polygons, -1, axis=1).reshape(n * m, 2) - a
    rx, ry = points[:, 0:1] - a[:, 0], points[:, 1:2] - a[:, 1]  # (k, E)
    t = np.clip((rx * ab[:, 0] + ry * ab[:, 1]) / (ab * ab).sum(1), 0.0, 1.0)
    dx, dy = rx - t * ab[:, 0], ry - t * ab[:, 1]
    d2 = dx * dx + dy * dy
    edge = np.argmin(d2, axis=1)
    every = np.arange(len(points))
    closest = a[edge] + t[every, edge, None] * ab[edge]
    distance = np.sqrt(d2[every, edge])
    cross = ab[:, 0] * ry - ab[:, 1] * rx  # (k, E), >= 0 on the inner side of a counter-clockwise edge
    inside = (cross.reshape(len(points), n, m) >= 0).all(axis=2).any(axis=1)
    closest[inside] = points[inside]
    return closest, np.where(inside, 0.0, distance)


def path_half_width_limits(points: np.ndarray, target: np.ndarray, polygons: np.ndarray) -> np.ndarray:
    """For each point p (k, 2): the largest half-width h such that the rectangle from p to ``target``
    ({along in [0, |target - p|], |across| < h}) misses every convex polygon (n, m, 2); inf if none limits it.

    A polygon clipped to the rectangle's length is convex; its vertices are the polygon's corners
    inside the slab 0 <= along <= length plus the edges' crossings of the slab's two lines. Its
    limit is 0 if those vertices lie on both sides of the centre line, else their smallest |across|:
    the smallest of them when all are above the line, minus the largest when all are below.
    """
    n, m, _ = polygons.shape
    axis = target - points
    length = np.linalg.norm(axis, axis=1)
    u = axis / np.where(length > 0, length, 1.0)[:, None]
    ux, uy = u[:, 0:1], u[:, 1:2]  # (k, 1)
    origin_along, origin_across = points[:, 0:1] * ux + points[:, 1:2] * uy, points[:, 1:2] * ux - points[:, 0:1] * uy

    def frame(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every vertex (n * m) seen from every point (k): along u, and along the normal (-u_y, u_x)."""
        x, y = vertices.reshape(n * m, 2).T
        return x * ux + y * uy - origin_along, y * ux - x * uy - origin_across  # (k, n * m) each

    along, across = frame(polygons)
    along1, across1 = frame(np.roll(polygons, -1, axis=1))  # each edge's end
    length = length[:, None]
    in_slab = (along >= 0) & (along <= length)
    highest = np.where(in_slab, across, -np.inf)
    lowest = np.where(in_slab, across, np.inf)
    step = along1 - along
    moving = step != 0
    safe_step = np.where(moving, step, 1.0)
    for line in (0.0, length):
        t = (line - along) / safe_step
        crossing = across + t * (across1 - across)
        hit = moving & (t >= 0) & (t <= 1)
        highest = np.maximum(highest, np.where(hit, crossing, -np.inf))
        lowest = np.minimum(lowest, np.where(hit, crossing, np.inf))
    highest = highest.reshape(-1, n, m).max(axis=2)  # (k, n) over each clipped polygon's vertices
    lowest = lowest.reshape(-1, n, m).min(axis=2)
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
    closest, l1 = nearest_obstacle_points(points, polygons)
    theta = _angle(closest - points, target - points)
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
