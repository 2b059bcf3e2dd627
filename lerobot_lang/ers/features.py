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
computed once and "the robot can store this map, and recall it" (ch. 3). With the approaches in the
base's bearing frame (the default) that map is a function of L2 alone, so it adds nothing.

Optionally (ours, not the seed's: :data:`SCENE_MAP`) a coarse map of where the clutter stands, read
in the frame of the base's line to the cup, so that it turns with the scene as the labels do. The
seed's five summarise the clutter by its nearest obstacle, one force-field sum and one rectangle;
the estimator's error grew with the obstacle count whatever learner, label resolution or training
set size we tried (RESULTS.md, issue 16), because they cannot say which of the cup's sides are
blocked. The map: 8 approach clearances (the free half-width of a corridor CLEARANCE_LENGTH long
running out of the cup towards each of the 8 approach azimuths), the tallest obstacle in 4 radial
bands around the cup at 16 azimuths, and the tallest obstacle at 3 distances around the base at 8
azimuths, all looked up in one height raster of the scene (``cv2.fillConvexPoly``).
"""

from __future__ import annotations

import functools

import numpy as np

from lerobot_lang.ers.scene import ErsScene

FEATURES = ("L1", "L2", "theta", "L3", "FF")
EMPTY_ERS = "ERS_empty"
# The scene map (ours): its azimuths are relative to the base's bearing from the cup (index 0: the
# cup's side facing the base, then counter-clockwise), as the approaches of ``approach_frame`` "bearing".
MAP_AZIMUTHS = 8  # clearances and the base's surroundings: the seed's pi/4 approach spacing
POLAR_AZIMUTHS = 16  # the clutter around the cup
CLEARANCE_LENGTH, CLEARANCE_CAP = 0.25, 0.15  # m: corridor length out of the cup, the widest half-width reported
POLAR_BANDS = ((0.10, 0.25), (0.25, 0.45), (0.45, 0.70), (0.70, 1.20))  # m from the cup's centre
BASE_RADII = (0.10, 0.20, 0.35)  # m from the base
PROFILE_BINS = 144  # azimuth bins of the profiles round the cup (2.5 deg: every map azimuth falls on a bin)
POLAR_RADII = np.arange(0.10, 1.201, 0.05)  # m, the samples the polar bands pool
POLAR_HALF_WINDOW = 4  # bins either side pooled into an azimuth (+-10 deg)
RASTER_CELL, RASTER_HALF = 0.02, 2.0  # m: the height raster covers [-2, 2]^2 m around the cup
RASTER_N = int(round(2 * RASTER_HALF / RASTER_CELL))  # cells a side
SCENE_MAP = (tuple(f"clearance_{j}" for j in range(MAP_AZIMUTHS))
             + tuple(f"polar_{j}_{b}" for j in range(POLAR_AZIMUTHS) for b in range(len(POLAR_BANDS)))
             + tuple(f"base_{j}_{r}" for j in range(MAP_AZIMUTHS) for r in range(len(BASE_RADII))))
FEATURE_SETS = (FEATURES, (*FEATURES, EMPTY_ERS), (*FEATURES, *SCENE_MAP))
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


def height_raster(polygons: np.ndarray, heights: np.ndarray) -> np.ndarray:
    """(n, n) float32, row y, column x: the tallest of the footprints (m, 4, 2) of the given heights on
    each RASTER_CELL (0: free); the lowest are filled first, so the tallest is left on top."""
    import cv2

    raster = np.zeros((RASTER_N, RASTER_N), np.float32)
    shift = 4  # vertices to 1/16 of a cell
    cells = (polygons + RASTER_HALF) / RASTER_CELL - 0.5  # OpenCV's pixel (i, j) is centred on (i, j)
    vertices = np.rint(cells * (1 << shift)).astype(np.int32)
    for i in np.argsort(heights, kind="stable"):
        cv2.fillConvexPoly(raster, vertices[i], float(heights[i]), lineType=cv2.LINE_8, shift=shift)
    return raster


def raster_index(xy: np.ndarray) -> np.ndarray:
    """Each point's (..., 2) cell in the flattened raster, -1 off the raster."""
    ij = np.floor((xy + RASTER_HALF) / RASTER_CELL).astype(np.intp)
    on = ((ij >= 0) & (ij < RASTER_N)).all(axis=-1)
    return np.where(on, ij[..., 1] * RASTER_N + ij[..., 0], -1)


def heights_at(raster: np.ndarray, index: np.ndarray) -> np.ndarray:
    """The raster's height at each :func:`raster_index` (0 off the raster)."""
    return np.where(index >= 0, raster.ravel()[np.maximum(index, 0)], 0.0)


_RAYS = np.stack([np.cos(2 * np.pi * np.arange(PROFILE_BINS) / PROFILE_BINS),
                  np.sin(2 * np.pi * np.arange(PROFILE_BINS) / PROFILE_BINS)], axis=1)  # (bins, 2) unit azimuths
_POLAR_CELLS = raster_index(POLAR_RADII[None, :, None] * _RAYS[:, None, :])  # (bins, radii) round the cup
_BAND_MASKS = [(POLAR_RADII >= lo) & (POLAR_RADII < hi) for lo, hi in POLAR_BANDS]


def _profile_bins(bearing: np.ndarray, n_azimuth: int) -> np.ndarray:
    """(k, n_azimuth): the profile bin of each azimuth bearing + 2 pi j / n_azimuth (nearest bin)."""
    turns = bearing[:, None] / (2 * np.pi) + np.arange(n_azimuth) / n_azimuth
    return np.rint(turns * PROFILE_BINS).astype(np.intp) % PROFILE_BINS


def _base_offsets(points: np.ndarray) -> np.ndarray:
    """(k, MAP_AZIMUTHS * len(BASE_RADII), 2): the samples round each base, azimuth j counter-clockwise
    from its line to the cup, every radius of BASE_RADII (the same offsets turned by each bearing)."""
    distance = np.linalg.norm(points, axis=1, keepdims=True)
    u = -points / np.where(distance > 0, distance, 1.0)  # towards the cup (+x at the cup itself)
    u[distance[:, 0] == 0] = (1.0, 0.0)
    v = np.stack([-u[:, 1], u[:, 0]], axis=1)
    angle = 2 * np.pi * np.arange(MAP_AZIMUTHS) / MAP_AZIMUTHS
    along = (np.cos(angle)[:, None] * np.array(BASE_RADII)).ravel()
    across = (np.sin(angle)[:, None] * np.array(BASE_RADII)).ravel()
    return u[:, None] * along[None, :, None] + v[:, None] * across[None, :, None]


@functools.lru_cache(maxsize=4)
def _point_geometry(key: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What the map reads at each base position, the same in every scene: the clearance bins, the polar
    bins, and the raster cells of the base's samples (k, A * radii); keyed by the points' bytes (one grid)."""
    points = np.frombuffer(key, dtype=np.float64).reshape(-1, 2)
    bearing = np.arctan2(points[:, 1], points[:, 0])
    return (_profile_bins(bearing, MAP_AZIMUTHS), _profile_bins(bearing, POLAR_AZIMUTHS),
            raster_index(points[:, None] + _base_offsets(points)))


def scene_map_features(scene: ErsScene, points: np.ndarray) -> np.ndarray:
    """The (len(points), len(SCENE_MAP)) map of the clutter (ours, see the module docstring)."""
    points = np.ascontiguousarray(points, dtype=np.float64)
    k = len(points)
    if not scene.obstacles:
        return np.concatenate([np.full((k, MAP_AZIMUTHS), CLEARANCE_CAP), np.zeros((k, len(SCENE_MAP) - MAP_AZIMUTHS))], 1)
    clearance_bins, polar_bins, base_cells = _point_geometry(points.tobytes())
    polygons = np.stack([o.corners() for o in scene.obstacles])
    clearance = np.minimum(path_half_width_limits(CLEARANCE_LENGTH * _RAYS, np.zeros(2), polygons), CLEARANCE_CAP)
    raster = height_raster(polygons, np.array([o.sz for o in scene.obstacles]))
    around_cup = heights_at(raster, _POLAR_CELLS)  # (bins, radii)
    bands = np.stack([around_cup[:, mask].max(axis=1) for mask in _BAND_MASKS], axis=1)  # (bins, bands)
    window = np.arange(-POLAR_HALF_WINDOW, POLAR_HALF_WINDOW + 1)
    bands = bands[(np.arange(PROFILE_BINS)[:, None] + window) % PROFILE_BINS].max(axis=1)  # pooled over +-window
    around_base = heights_at(raster, base_cells)  # (k, A * radii)
    return np.concatenate([clearance[clearance_bins], bands[polar_bins].reshape(k, -1), around_base], axis=1)


def feature_matrix(names: tuple[str, ...], scene: ErsScene, points: np.ndarray,
                   empty_ers: np.ndarray | None = None) -> np.ndarray:
    """The estimator's input: the five features, plus ERS_empty or the scene map when ``names`` asks for it."""
    if tuple(names) not in FEATURE_SETS:
        raise ValueError(f"unknown feature set {names}")
    five = scene_features(scene, points)
    if SCENE_MAP[0] in names:
        return np.concatenate([five, scene_map_features(scene, points)], axis=1)
    if EMPTY_ERS not in names:
        return five
    if empty_ers is None or len(empty_ers) != len(points):
        raise ValueError("the ERS_empty feature needs the empty-scene ERS of every grid point")
    return np.column_stack([five, empty_ers])
