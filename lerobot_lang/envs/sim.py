"""MuJoCo state of one tabletop episode: physics, rendering, detections and the LP metrics' raw quantities."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np

from lerobot_lang.envs import scene as sc
from lerobot_lang.envs.boxes import GeometricBoxes, PixelBoxes
from lerobot_lang.envs.rendering import SceneRenderer
from lerobot_lang.tasks import CONTROL_HZ

N_DETECTIONS = 6
SUBSTEPS = round(1.0 / (CONTROL_HZ * sc.TIMESTEP))
GRIPPER_RATE = 1.0 / 6  # closure change per control step (0 -> 1 in 0.3 s)
GRASP_CLOSURE = 0.5  # commanded closure above which a squeezed cup is held
JOINT_LIMITS = np.array([[-2 * np.pi, 2 * np.pi]] * 6 + [[0.0, 1.0]], dtype=np.float32)


class PhysicsUnstable(RuntimeError):
    """Raised when MuJoCo's state diverges (NaN/inf or a bad-acceleration warning)."""


class TabletopSim:
    """One compiled scene. Rebuilt on every reset (compiling takes ~5 ms)."""

    def __init__(self, layout: sc.SceneLayout, camera_size=(128, 128), cameras=("top",)):
        self.layout = layout
        self.camera_size = tuple(camera_size)
        self.cameras = tuple(cameras)
        xml = sc.build_mjcf(layout, self.camera_size, front_camera="front" in self.cameras)
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.arm_qpos = np.array([m.joint(j).qposadr[0] for j in sc.ARM_JOINTS])
        self.arm_dof = np.array([m.joint(j).dofadr[0] for j in sc.ARM_JOINTS])
        self.finger_qpos = m.joint("finger_left").qposadr[0]
        self.tcp_site = m.site("tcp").id
        self.obj_bodies = np.array([m.body(o.body).id for o in layout.objects])
        self.geom_to_obj = np.full(m.ngeom + 1, -1, dtype=np.int64)  # last slot: background (-1 ids)
        for k, b in enumerate(self.obj_bodies):
            self.geom_to_obj[np.flatnonzero(m.geom_bodyid == b)] = k
        self.is_finger = np.isin(m.geom_bodyid, [m.body(n).id for n in ("finger_left", "finger_right")])
        self.cup_indices = [k for k, o in enumerate(layout.objects) if o.spec.kind == "cup"]
        self.weld_ids = {k: m.equality(f"grasp_{layout.objects[k].body}").id for k in self.cup_indices}
        self.ball_bodies = {k: np.array([m.body(f"ball_{layout.objects[k].index}_{i}").id
                                         for i in range(sc.BALLS_PER_CUP)]) for k in self.cup_indices}
        self._index_arrays()
        self.boxes = GeometricBoxes(m, self.obj_bodies, self.camera_size)
        self.gripper = 0.0
        self.held: int | None = None
        self._renderer: SceneRenderer | None = None

    def _index_arrays(self) -> None:
        """The index arrays of the per-step queries: balls, cups, bowls, detection rows."""
        objects = self.layout.objects
        self.ball_ids = np.array([b for k in self.cup_indices for b in self.ball_bodies[k]], dtype=np.int64)
        self.cup_bodies = self.obj_bodies[self.cup_indices]
        self.is_cup = np.isin(np.arange(len(objects) + 1), self.cup_indices)  # last slot: no object (-1)
        self.bowl_indices = [k for k, o in enumerate(objects) if o.spec.kind == "bowl"]
        self.bowl_bodies = self.obj_bodies[self.bowl_indices]
        self.bowl_radius = np.array([sc.BOWL_RADIUS[objects[k].spec.size] for k in self.bowl_indices])
        self.bowl_round = np.array([objects[k].spec.shape == "round" for k in self.bowl_indices], dtype=bool)
        # LP's objects first, in scene order; distractors fill the free rows.
        rows = sorted(range(len(objects)), key=lambda k: objects[k].spec.class_id == 0)[:N_DETECTIONS]
        self.row_objects = np.array(rows, dtype=np.int64)
        self.row_classes = np.array([objects[k].spec.class_id for k in rows], dtype=np.float64)

    # ---------------------------------------------------------------------------------- state
    def set_arm(self, q: np.ndarray, gripper: float = 0.0) -> None:
        """Teleport the arm (used at reset) and aim the actuators at the same pose."""
        self.data.qpos[self.arm_qpos] = q
        self.data.ctrl[:6] = q
        self.gripper = float(gripper)
        self.data.qpos[self.finger_qpos] = self.data.qpos[self.finger_qpos + 1] = self._finger_target()
        self.data.ctrl[6:8] = self._finger_target()
        mujoco.mj_forward(self.model, self.data)

    def state(self) -> np.ndarray:
        """7-d observation.state: 6 joint angles (rad) + the gripper's closure (0 open .. 1 closed)."""
        return np.append(self.data.qpos[self.arm_qpos], self.gripper).astype(np.float32)

    def _finger_target(self) -> float:
        return sc.FINGER_TRAVEL * self.gripper

    def step(self, action: np.ndarray) -> None:
        """Apply one 20 Hz control step: absolute joint targets and a rate-limited gripper closure."""
        self.data.ctrl[:6] = action[:6]
        self.gripper += float(np.clip(action[6] - self.gripper, -GRIPPER_RATE, GRIPPER_RATE))
        self.data.ctrl[6:8] = self._finger_target()
        for _ in range(SUBSTEPS):
            mujoco.mj_step(self.model, self.data)
        self._check_stable()
        self._update_grasp()

    def _check_stable(self) -> None:
        d = self.data
        if not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()) or d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
            raise PhysicsUnstable("MuJoCo state diverged (NaN/inf or bad acceleration)")

    # ---------------------------------------------------------------------------------- grasp
    def _squeezed_cup(self) -> int | None:
        """The cup touched by both fingers, if any (the first such cup in contact order)."""
        pairs = self.data.contact.geom.reshape(-1, 2)
        fingers, others = pairs.ravel(), pairs[:, ::-1].ravel()  # each contact both ways round
        cups = self.geom_to_obj[others]
        touching = self.is_finger[fingers] & self.is_cup[cups]
        cups, bodies = cups[touching], self.model.geom_bodyid[fingers[touching]]
        return next((k for k in dict.fromkeys(cups.tolist()) if np.unique(bodies[cups == k]).size == 2), None)

    def _update_grasp(self) -> None:
        # Grasp assist: friction alone makes a pour's 180 deg roll slip, so while the gripper is
        # commanded closed and both fingers touch a cup, a weld holds the cup where it is.
        if self.held is not None and self.gripper < GRASP_CLOSURE:
            self.release()
        if self.held is None and self.gripper >= GRASP_CLOSURE:
            k = self._squeezed_cup()
            if k is not None:
                self._weld(k)

    def _weld(self, k: int) -> None:
        m, d = self.model, self.data
        g, b = m.body("gripper").id, self.obj_bodies[k]
        eq = self.weld_ids[k]
        rel_pos = d.xmat[g].reshape(3, 3).T @ (d.xpos[b] - d.xpos[g])
        q_inv = np.zeros(4)
        mujoco.mju_negQuat(q_inv, d.xquat[g])
        rel_quat = np.zeros(4)
        mujoco.mju_mulQuat(rel_quat, q_inv, d.xquat[b])
        m.eq_data[eq, 3:6] = rel_pos
        m.eq_data[eq, 6:10] = rel_quat
        d.eq_active[eq] = 1
        self.held = k

    def release(self) -> None:
        if self.held is not None:
            self.data.eq_active[self.weld_ids[self.held]] = 0
            self.held = None

    # ---------------------------------------------------------------------------------- queries
    def tcp(self) -> np.ndarray:
        return self.data.site_xpos[self.tcp_site].copy()

    def object_pos(self, k: int) -> np.ndarray:
        return self.data.xpos[self.obj_bodies[k]].copy()

    def object_up(self, k: int) -> np.ndarray:
        return self.data.xmat[self.obj_bodies[k]].reshape(3, 3)[:, 2].copy()

    def closest_object(self, exclude: int | None = None, point: np.ndarray | None = None) -> int:
        """Index of the object closest to ``point`` (default: the TCP) in the table plane; ``exclude`` skipped."""
        xy = (self.tcp() if point is None else np.asarray(point))[:2]
        d = np.linalg.norm(self.data.xpos[self.obj_bodies, :2] - xy, axis=1)
        if exclude is not None:
            d[exclude] = np.inf
        return int(np.argmin(d))

    def ball_positions(self) -> np.ndarray:
        return self.data.xpos[self.ball_ids]

    def _balls_in_frames(self, bodies: np.ndarray) -> np.ndarray:
        """(len(bodies), balls, 3): every ball's position in the frame of each of ``bodies``."""
        d = self.data
        return (self.ball_positions()[None] - d.xpos[bodies][:, None]) @ d.xmat[bodies].reshape(-1, 3, 3)

    def balls_in_cups(self) -> np.ndarray:
        """Per ball: is it still inside any cup (in the cup's frame, within its radius and height)?"""
        rel = self._balls_in_frames(self.cup_bodies)
        inside = (np.hypot(rel[..., 0], rel[..., 1]) < sc.CUP_RADIUS) & (rel[..., 2] > -0.01) & (rel[..., 2] < sc.CUP_HEIGHT)
        return inside.any(axis=0)

    def balls_in_bowls(self) -> dict[int, int]:
        """Number of balls resting inside each bowl (bowl index -> count)."""
        rel = self._balls_in_frames(self.bowl_bodies)
        r = self.bowl_radius[:, None]
        flat = np.where(self.bowl_round[:, None], np.hypot(rel[..., 0], rel[..., 1]) < r,
                        (np.abs(rel[..., 0]) < r) & (np.abs(rel[..., 1]) < r))
        counts = np.sum(flat & (rel[..., 2] > -0.01) & (rel[..., 2] < sc.BOWL_HEIGHT + 0.02), axis=1)
        return dict(zip(self.bowl_indices, counts.tolist(), strict=True))

    # ---------------------------------------------------------------------------------- rendering
    def _scene_renderer(self) -> SceneRenderer:
        if self._renderer is None:
            self._renderer = SceneRenderer(self.model, *self.camera_size)
        return self._renderer

    def render(self, camera: str = "top") -> np.ndarray:
        return self._scene_renderer().rgb(self.data, self.model.camera(camera).id)

    def detections(self, camera: str = "top", method: str = "auto") -> np.ndarray:
        """LP's 6x5 detection rows ``[class_id, ymin, xmin, ymax, xmax]`` of what ``camera`` sees.

        An oracle detector: every visible object gets the box of the pixels that show it, in [0, 1]
        image coordinates (rows ``ymin * h .. ymax * h``, end-exclusive, likewise columns); a pixel
        shows an object when the object is what the camera meets at the pixel's centre. Each object
        keeps its row for the whole episode (LP's objects first, in scene order; distractors fill any
        free rows with class 0, as LP keeps the box of a low-score detection but zeroes its class).
        A fully hidden object's row is all zeros. Balls and the robot get no row; they only hide
        what is behind them.

        ``method="segmentation"`` reads the boxes off a segmentation render; ``"auto"`` computes them
        from the geometry (:meth:`geometric_detections`) and renders, drawing only the geoms that
        matter, the boxes the geometry cannot settle. The two agree within 1 px.
        """
        if method == "segmentation":
            return self._rows(*self._segmentation_boxes(camera))
        if method != "auto":
            raise ValueError(f"method must be 'auto' or 'segmentation', got {method!r}")
        found = self._pixel_boxes(camera)
        if found.unsettled.size:
            boxes, seen = self._segmentation_boxes(camera, drawn=found.needed_geoms)
            found.boxes[found.unsettled], found.seen[found.unsettled] = boxes[found.unsettled], seen[found.unsettled]
        return self._rows(found.boxes, found.seen)

    def geometric_detections(self, camera: str = "top") -> np.ndarray | None:
        """:meth:`detections` from the geometry alone (:mod:`lerobot_lang.envs.boxes`); None on a frame
        where a box needs the segmentation render (occlusion moves an edge by more than a pixel, ...)."""
        found = self._pixel_boxes(camera)
        return None if found.unsettled.size else self._rows(found.boxes, found.seen)

    def _pixel_boxes(self, camera: str) -> PixelBoxes:
        quiet = np.zeros(self.model.nbody, dtype=bool)
        quiet[self.ball_ids[self.balls_in_cups()]] = True  # a ball in its cup cannot hide the cup's edges
        return self.boxes.pixel_boxes(self.data, self.model.camera(camera).id, quiet)

    def _segmentation_boxes(self, camera: str, drawn: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Per object its pixel box ``[y0, x0, y1, x1)`` and whether any pixel shows it, from a segmentation
        render; ``drawn``: draw only these geoms (a mask; the boxes of the objects they hold and overlap
        are exact, as the other geoms do not reach them)."""
        alpha = self.model.geom_rgba[:, 3].copy()
        if drawn is not None:
            self.model.geom_rgba[~drawn, 3] = 0.0  # mjv_updateScene leaves out transparent geoms
        try:
            geom_ids = self._scene_renderer().geom_ids(self.data, self.model.camera(camera).id)
        finally:
            self.model.geom_rgba[:, 3] = alpha
        labels = self.geom_to_obj[geom_ids] + 1  # 0 = background / robot / balls
        h, w = labels.shape
        n = len(self.layout.objects) + 1
        # Which rows / columns each object covers, in two bincounts over the label image.
        in_row = np.bincount((np.arange(h)[:, None] * n + labels).ravel(), minlength=h * n).reshape(h, n)[:, 1:] > 0
        in_col = np.bincount((np.arange(w)[None, :] * n + labels).ravel(), minlength=w * n).reshape(w, n)[:, 1:] > 0
        boxes = np.stack([in_row.argmax(0), in_col.argmax(0), h - in_row[::-1].argmax(0), w - in_col[::-1].argmax(0)], 1)
        return boxes, in_row.any(0)

    def _rows(self, boxes: np.ndarray, seen: np.ndarray) -> np.ndarray:
        """The detection rows of per-object pixel boxes (see :meth:`detections`)."""
        h, w = self.camera_size
        k = self.row_objects
        out = np.zeros((N_DETECTIONS, 5), dtype=np.float32)
        out[: len(k)] = np.where(seen[k, None], np.column_stack([self.row_classes, boxes[k] / [h, w, h, w]]), 0.0)
        return out

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
