"""Detection boxes from geometry: the objects' vertices projected through the camera, no render.

:meth:`TabletopSim.detections` boxes the pixels that show each object. A segmentation render gives
them, at the cost of a second frame; the geometry settles most boxes without one:

* **Silhouette extent.** An object's silhouette is the projection of its geoms as MuJoCo draws them,
  so its extent is that of their vertices (:func:`geom_vertices`: box corners, the rims of the
  ``numslices``-sided cylinders, the latitude-longitude vertices of tessellated spheres and capsules,
  mesh vertices) projected with the camera's pose (``cam_xpos``, ``cam_xmat``), ``fovy`` and the image
  size. A pixel is the object's when its centre lies inside the silhouette (OpenGL's rule), so an
  extent ``v0 .. v1`` covers the rows ``ceil(v0 - 1/2) .. floor(v1 - 1/2)``.
* **Occlusion** only removes pixels: if nothing nearer the camera (another object, a piece of a robot
  or distractor geom, a ball out of its cup) reaches into an object's box and the box lies inside the
  image, the box stands. Otherwise each edge that the image cuts, or whose silhouette vertex such a
  thing comes near, gets a ray through each pixel centre of its band (its ``BAND`` outermost lines
  and a 1 px ring outside; ``mj_multiRay`` over the geoms the renderer draws). The edge stands on
  the outermost line that shows the object, or moves in by one line, if that line or the next holds
  a *firm* pixel of the object: one with no occluder among its four neighbours. Rays meet the exact
  shapes where the renderer draws polygons, so a pixel beside an occluder may flip in the render;
  and an edge hidden deeper could hold a pixel peeking past the occluder's polygon anywhere.
* **Unsettled** boxes (any other, or past the ray budget, or any vertex nearer the camera than the
  near plane) need a segmentation render; :class:`PixelBoxes` names them and the geoms that render
  must draw (those objects, whatever reaches into their boxes, a table they sink into), all other
  geoms can be left out.

The settled boxes agree with the segmentation render's within 1 px (``tests/test_geometric_boxes.py``):
a vertex can poke past a row's centre without the silhouette holding any pixel centre of that row,
and a ray-trimmed edge may be one line off.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import mujoco
import numpy as np

DRAWN_GROUPS = np.array([1, 1, 1, 0, 0, 0], dtype=np.uint8)  # mjvOption's default geomgroup: what Renderer draws
OVERLAP_MARGIN = 0.5  # px added around every box in the overlap test (polygon / vertex rounding)
RAY_BUDGET = 0.25  # rays per image pixel past which a segmentation render is cheaper (~1 us a ray, 128x128)
BAND = 4  # lines along a box edge that rays look at where something may hide the edge
TIP_CLEARANCE = 2 + OVERLAP_MARGIN  # px: the edge's own pixel (a line in for a sliver), its neighbours, rounding
_CUBE = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=np.float64)


def _unit_sphere(slices: int, stacks: int) -> np.ndarray:
    """Vertices of a ``slices`` x ``stacks`` latitude-longitude unit sphere (each pole once)."""
    polar = np.pi * np.arange(1, stacks) / stacks
    azimuth = 2 * np.pi * np.arange(slices) / slices
    ring = np.sin(polar)[:, None, None] * np.stack([np.cos(azimuth), np.sin(azimuth), np.zeros(slices)], -1)
    ring[..., 2] = np.cos(polar)[:, None]
    return np.concatenate([ring.reshape(-1, 3), [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]])


def geom_vertices(model: mujoco.MjModel, geom: int) -> np.ndarray:
    """(n, 3) vertices of ``geom`` as the renderer tessellates it, in the geom's frame."""
    kind, size = mujoco.mjtGeom(model.geom_type[geom]), model.geom_size[geom]
    slices, stacks = model.vis.quality.numslices, model.vis.quality.numstacks
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return _CUBE * size
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        azimuth = 2 * np.pi * np.arange(slices) / slices
        rim = size[0] * np.stack([np.cos(azimuth), np.sin(azimuth)], -1)
        return np.concatenate([np.column_stack([rim, np.full(slices, z)]) for z in (-size[1], size[1])])
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return _unit_sphere(slices, stacks) * size[0]
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return _unit_sphere(slices, stacks) * size
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        cap = _unit_sphere(slices, stacks) * size[0]
        return np.concatenate([cap - [0.0, 0.0, size[1]], cap + [0.0, 0.0, size[1]]])
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = model.geom_dataid[geom]
        start = model.mesh_vertadr[mesh]
        return model.mesh_vert[start:start + model.mesh_vertnum[mesh]].astype(np.float64)
    raise ValueError(f"geom {geom}: no vertices for a {kind.name} geom")


def _in_body_frame(model: mujoco.MjModel, geom: int, points: np.ndarray) -> np.ndarray:
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.geom_quat[geom])
    return points @ rot.reshape(3, 3).T + model.geom_pos[geom]


def _pieces(points: np.ndarray) -> list[np.ndarray]:
    """The corners of the points' axis-aligned bounding box, sliced across its longest side into about
    cubes: the pieces of a long arm link cover far less of the image than its whole box."""
    low, high = points.min(0), points.max(0)
    size = high - low
    axis = int(np.argmax(size))
    cuts = np.linspace(low[axis], high[axis], max(1, int(np.ceil(size[axis] / max(np.delete(size, axis).max(), 1e-6)))) + 1)
    out = []
    for start, stop in itertools.pairwise(cuts):
        lo, hi = low.copy(), high.copy()
        lo[axis], hi[axis] = start, stop
        out.append((lo + hi) / 2 + _CUBE * (hi - lo) / 2)
    return out


def _band_grid(box: np.ndarray, side: int) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols), each (BAND + 1, length + 2): the pixels of a box's edge band on ``side`` (0 top, 1 left,
    2 bottom, 3 right), line after line from the ring just outside the box inwards, each line from one
    end of the ring to the other."""
    y0, x0, y1, x1 = (int(v) for v in box)
    depth = np.arange(-1, BAND)[:, None]
    along = np.arange(-1, (x1 - x0 if side % 2 == 0 else y1 - y0) + 1)[None, :]
    line = {0: y0 + depth, 1: x0 + depth, 2: y1 - 1 - depth, 3: x1 - 1 - depth}[side]
    start = x0 if side % 2 == 0 else y0
    rows, cols = (line, start + along) if side % 2 == 0 else (start + along, line)
    return np.broadcast_arrays(rows, cols)


def _band_edge(mine: np.ndarray, hidden: np.ndarray) -> int | None:
    """How far an edge moves in (0 or 1), from ray grids over its band (:func:`_band_grid`), or None if the
    band does not settle it: the object shows on neither of its outermost two lines, or there is no
    *firm* pixel showing it on that line or the next: one whose four neighbours are no occluder."""
    inward = 0 if mine[1, 1:-1].any() else 1 if mine[2, 1:-1].any() else None
    if inward is None:
        return None
    near = ~(hidden[:-2, 1:-1] | hidden[2:, 1:-1] | hidden[1:-1, :-2] | hidden[1:-1, 2:])  # lines 0 .. BAND - 2
    firm = mine[1:-1, 1:-1] & near
    return inward if firm[inward:inward + 2].any() else None


@dataclass
class PixelBoxes:
    """Per object its pixel box ``[y0, x0, y1, x1)`` (int, end-exclusive) and whether a pixel shows it."""

    boxes: np.ndarray
    seen: np.ndarray
    unsettled: np.ndarray
    """Objects whose box only a segmentation render can settle (their ``boxes`` and ``seen`` are not final)."""
    needed_geoms: np.ndarray
    """Per model geom: must a render that settles them draw it."""


class GeometricBoxes:
    """Pixel boxes of a scene's objects in images of ``image_size`` (h, w), from the geometry (module doc).

    Built once per compiled scene: the objects' drawn vertices and the box corners of the pieces of every
    other drawn geom (the occluders, :func:`_pieces`), each in its body's frame. Group ``k < n_objects``
    is object ``k``, each later group an occluder piece.
    """

    def __init__(self, model: mujoco.MjModel, object_bodies, image_size: tuple[int, int]):
        self.model = model
        self.h, self.w = image_size
        drawn = (DRAWN_GROUPS[np.clip(model.geom_group, 0, 5)] > 0) & (model.geom_rgba[:, 3] > 0)
        plane = model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE
        self.planes = np.flatnonzero(drawn & plane)  # they hide only what sinks below them (into the table)
        self.solid = drawn & ~plane  # the geoms that can hide an object
        self.geom_object = np.full(model.ngeom + 1, -1, dtype=np.int64)  # last slot: a ray that hits nothing
        groups = []
        for k, body in enumerate(object_bodies):
            geoms = np.flatnonzero(model.geom_bodyid == body)
            self.geom_object[geoms] = k
            if not self.solid[geoms].any():
                raise ValueError(f"object body {body} has no drawn geom")
            groups.append(np.concatenate([_in_body_frame(model, g, geom_vertices(model, g)) for g in geoms[self.solid[geoms]]]))
        self.n_objects = len(groups)
        self._object_points = sum(len(p) for p in groups)
        pieces = [(g, piece) for g in np.flatnonzero(self.solid & (self.geom_object[:-1] < 0))
                  for piece in _pieces(geom_vertices(model, g))]
        groups += [_in_body_frame(model, g, piece) for g, piece in pieces]
        self.group_geom = np.array([-1] * self.n_objects + [g for g, _ in pieces], dtype=np.int64)
        self.group_body = np.concatenate([np.asarray(object_bodies, dtype=np.int64),
                                          model.geom_bodyid[self.group_geom[self.n_objects:]]])
        self._points = np.concatenate(groups)
        self._sizes = np.array([len(p) for p in groups])
        self._starts = np.cumsum(self._sizes) - self._sizes
        self._point_body = np.repeat(self.group_body, self._sizes)
        self._near = model.vis.map.znear * model.stat.extent
        self._far = model.vis.map.zfar * model.stat.extent
        self._image_box = np.array([self.h, self.w, self.h, self.w])
        self._image_centre = np.array([self.w / 2, self.h / 2])
        self._diagonal = (np.arange(self.n_objects), np.arange(self.n_objects))
        self._scales: dict[int, np.ndarray] = {}
        self._rays: dict[int, np.ndarray] = {}

    def pixel_boxes(self, data: mujoco.MjData, camera: int, quiet: np.ndarray | None = None) -> PixelBoxes:
        """The objects' boxes as ``camera`` sees them, settled where the geometry can (see the module doc).

        ``quiet``: a per-body mask of occluders that cannot hide an edge now (balls resting in a cup).
        """
        world = np.einsum("nij,nj->ni", data.xmat[self._point_body].reshape(-1, 3, 3), self._points)
        world += data.xpos[self._point_body]
        uvd, low, high = self._extents(world, data, camera)
        n, m = self.n_objects, OVERLAP_MARGIN
        if low[:, 2].min() <= self._near:  # the projection is meaningless: render everything
            everything = self.solid | np.isin(np.arange(self.model.ngeom), self.planes)
            return PixelBoxes(np.zeros((n, 4), dtype=np.int64), np.zeros(n, dtype=bool), np.arange(n), everything)
        boxes = np.concatenate([np.ceil(low[:n, 1::-1] - 0.5), np.floor(high[:n, 1::-1] - 0.5) + 1], 1).astype(np.int64)
        clipped = np.clip(boxes, 0, self._image_box)
        seen = (clipped[:, 2:] > clipped[:, :2]).all(1)
        # overlaps[g, k]: group g is nearer than some part of object k and reaches into its box.
        overlaps = ((low[:, None, :2] < boxes[:, 3:1:-1] + m) & (high[:, None, :2] > boxes[:, 1::-1] - m)).all(-1)
        overlaps &= (low[:, None, 2] < high[:n, 2]) & seen
        overlaps[self._diagonal] = False
        quiet = np.zeros(self.model.nbody, dtype=bool) if quiet is None else quiet
        hides = overlaps & ~quiet[self.group_body][:, None]
        suspects = np.flatnonzero(seen & (hides.any(0) | (boxes != clipped).any(1)))
        unsettled = suspects
        if suspects.size:
            extents = np.concatenate([low[:, :2], high[:, :2]], 1)  # [u0, v0, u1, v1] per group
            touched = [self._touched_sides(uvd, k, boxes[k], extents[hides[:, k]]) for k in suspects]
            unsettled = self._trim_by_rays(data, camera, boxes, suspects, np.array(touched), quiet)
        needed = self._needed(unsettled, overlaps, world, data) if unsettled.size else np.zeros(self.model.ngeom, bool)
        return PixelBoxes(boxes, seen, unsettled, needed)

    def _needed(self, unsettled: np.ndarray, overlaps: np.ndarray, world: np.ndarray, data: mujoco.MjData) -> np.ndarray:
        """The geoms a render must draw to settle ``unsettled``: theirs, whatever reaches into their boxes,
        and a plane they sink into (soft contacts sink a resting object a little into the table)."""
        groups = np.flatnonzero(overlaps[:, unsettled].any(1))
        needed = self.solid & np.isin(self.geom_object[:-1], np.concatenate([unsettled, groups[groups < self.n_objects]]))
        needed[self.group_geom[groups[groups >= self.n_objects]]] = True
        normals = data.geom_xmat[self.planes].reshape(-1, 3, 3)[:, :, 2]
        heights = world[: self._object_points] @ normals.T - np.sum(normals * data.geom_xpos[self.planes], axis=1)
        needed[self.planes[(np.minimum.reduceat(heights, self._starts[: self.n_objects])[unsettled] < 0).any(0)]] = True
        return needed

    def _extents(self, world: np.ndarray, data: mujoco.MjData, camera: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(points, 3): u (column), v (row) and depth of each point, in px and m; then (groups, 3) twice:
        each group's min and max of them."""
        cam = (world - data.cam_xpos[camera]) @ data.cam_xmat[camera].reshape(3, 3)
        depth = -cam[:, 2:]
        uvd = np.concatenate([cam[:, :2] / depth * self._pixel_scale(camera) + self._image_centre, depth], 1)
        return uvd, np.minimum.reduceat(uvd, self._starts), np.maximum.reduceat(uvd, self._starts)

    def _pixel_scale(self, camera: int) -> np.ndarray:
        """(f, -f): px per unit of x/depth and y/depth (rows grow downwards); MuJoCo's fovy is vertical."""
        if camera not in self._scales:
            f = 0.5 * self.h / np.tan(np.deg2rad(self.model.cam_fovy[camera]) / 2)
            self._scales[camera] = np.array([f, -f])
        return self._scales[camera]

    def _pixel_rays(self, camera: int) -> np.ndarray:
        """(h * w, 3): the unit direction through each pixel centre, row after row, in the camera's frame."""
        if camera not in self._rays:
            rows, cols = np.indices((self.h, self.w)).reshape(2, -1)
            centres = (np.column_stack([cols, rows]) + 0.5 - self._image_centre) / self._pixel_scale(camera)
            rays = np.column_stack([centres, -np.ones(rows.size)])
            self._rays[camera] = rays / np.linalg.norm(rays, axis=1, keepdims=True)
        return self._rays[camera]

    def _trim_by_rays(self, data: mujoco.MjData, camera: int, boxes: np.ndarray, suspects: np.ndarray,
                      touched: np.ndarray, quiet: np.ndarray) -> np.ndarray:
        """Settle the suspects' edges by rays (in place); return the suspects left unsettled.

        Only a ``touched`` edge (:meth:`_touched_sides`) needs rays: one through each pixel of its band,
        its ``BAND`` outermost lines and the ring just outside (:func:`_band_grid`, :func:`_band_edge`).
        """
        clipped = np.clip(boxes[suspects], 0, self._image_box)
        bands = [(i, side, *_band_grid(clipped[i], side)) for i, k in enumerate(suspects)
                 for side in np.flatnonzero(touched[i])]
        if not bands:
            return suspects[:0]
        rows, cols = (np.concatenate([b[j].ravel() for b in bands]) for j in (2, 3))
        inside = (rows >= 0) & (rows < self.h) & (cols >= 0) & (cols < self.w)
        if inside.sum() > RAY_BUDGET * self.h * self.w:
            return suspects
        hit = np.full(rows.size, -1, dtype=np.int64)
        hit[inside] = self._first_hits(data, camera, rows[inside], cols[inside])
        owner = self.geom_object[hit]
        occluder = ~inside | (self.solid[hit] & (hit >= 0) & ~quiet[self.model.geom_bodyid[hit]])
        unsettled, moves, start = set(), np.zeros_like(clipped), 0
        for i, side, band_rows, _ in bands:
            stop = start + band_rows.size
            mine = (owner[start:stop] == suspects[i]).reshape(band_rows.shape)
            inward = _band_edge(mine, occluder[start:stop].reshape(band_rows.shape) & ~mine)
            start = stop
            if inward is None or clipped[i, 2 + side % 2] - clipped[i, side % 2] < 3:  # lines 0 .. 2 in the box
                unsettled.add(i)
            else:
                moves[i, side] = inward if side < 2 else -inward
        settled = np.array([i not in unsettled for i in range(suspects.size)])
        boxes[suspects[settled]] = (clipped + moves)[settled]
        return suspects[~settled]

    def _touched_sides(self, uvd: np.ndarray, k: int, box: np.ndarray, extents: np.ndarray) -> np.ndarray:
        """(4,): may something hide the top, left, bottom, right edge of object k's box, or the image cut it?

        An edge stays while the silhouette's vertex on it shows with its neighbourhood: it lies in the image
        and nothing that hides the object (``extents``: their ``[u0, v0, u1, v1]``) comes within
        ``TIP_CLEARANCE`` px of it.
        """
        u, v = uvd[self._starts[k]:self._starts[k] + self._sizes[k], :2].T
        tips = np.array([[u[v.argmin()], v.min()], [u.min(), v[u.argmin()]], [u[v.argmax()], v.max()], [u.max(), v[u.argmax()]]])
        r = TIP_CLEARANCE
        near = ((extents[:, None, :2] < tips + r) & (extents[:, None, 2:] > tips - r)).all(-1).any(0)
        out_of_view = (tips < 0).any(1) | (tips > [self.w, self.h]).any(1)
        return near | out_of_view | (box != np.clip(box, 0, self._image_box))

    def _first_hits(self, data: mujoco.MjData, camera: int, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """The drawn geom first met by the ray through each pixel centre (-1: none)."""
        rays = self._pixel_rays(camera)[rows * self.w + cols] @ data.cam_xmat[camera].reshape(3, 3).T
        geom = np.empty(rows.size, dtype=np.int32)
        mujoco.mj_multiRay(self.model, data, data.cam_xpos[camera].copy(), rays.ravel(), DRAWN_GROUPS, 1, -1, geom,
                           np.empty(rows.size), None, rows.size, self._far)
        return geom
