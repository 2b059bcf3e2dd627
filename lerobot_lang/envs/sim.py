"""MuJoCo state of one tabletop episode: physics, rendering, detections and the LP metrics' raw quantities."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from lerobot_lang.envs import scene as sc  # noqa: E402
from lerobot_lang.tasks import CONTROL_HZ  # noqa: E402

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
        self.finger_geoms = {m.body(n).id for n in ("finger_left", "finger_right")}
        self.finger_geoms = set(np.flatnonzero(np.isin(m.geom_bodyid, list(self.finger_geoms))))
        self.cup_indices = [k for k, o in enumerate(layout.objects) if o.spec.kind == "cup"]
        self.weld_ids = {k: m.equality(f"grasp_{layout.objects[k].body}").id for k in self.cup_indices}
        self.ball_bodies = {k: np.array([m.body(f"ball_{layout.objects[k].index}_{i}").id
                                         for i in range(sc.BALLS_PER_CUP)]) for k in self.cup_indices}
        self.gripper = 0.0
        self.held: int | None = None
        self._renderer = None
        self._seg_renderer = None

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
        """The cup touched by both fingers, if any."""
        touched: dict[int, set] = {}
        d = self.data
        for c in d.contact[: d.ncon]:
            for finger, other in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
                if finger in self.finger_geoms:
                    k = self.geom_to_obj[other]
                    if k in self.weld_ids:
                        touched.setdefault(int(k), set()).add(self.model.geom_bodyid[finger])
        return next((k for k, fingers in touched.items() if len(fingers) == 2), None)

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
        d = [np.inf if k == exclude else np.linalg.norm(self.object_pos(k)[:2] - xy)
             for k in range(len(self.obj_bodies))]
        return int(np.argmin(d))

    def ball_positions(self) -> np.ndarray:
        ids = np.concatenate([self.ball_bodies[k] for k in self.cup_indices])
        return self.data.xpos[ids]

    def balls_in_cups(self) -> np.ndarray:
        """Per ball: is it still inside any cup (in the cup's frame, within its radius and height)?"""
        balls = self.ball_positions()
        inside = np.zeros(len(balls), dtype=bool)
        for k in self.cup_indices:
            rel = (balls - self.object_pos(k)) @ self.data.xmat[self.obj_bodies[k]].reshape(3, 3)
            inside |= (np.hypot(rel[:, 0], rel[:, 1]) < sc.CUP_RADIUS) & (rel[:, 2] > -0.01) & (rel[:, 2] < sc.CUP_HEIGHT)
        return inside

    def balls_in_bowls(self) -> dict[int, int]:
        """Number of balls resting inside each bowl (bowl index -> count)."""
        balls = self.ball_positions()
        out = {}
        for k, o in enumerate(self.layout.objects):
            if o.spec.kind != "bowl":
                continue
            rel = (balls - self.object_pos(k)) @ self.data.xmat[self.obj_bodies[k]].reshape(3, 3)
            r = sc.BOWL_RADIUS[o.spec.size]
            if o.spec.shape == "round":
                flat = np.hypot(rel[:, 0], rel[:, 1]) < r
            else:
                flat = (np.abs(rel[:, 0]) < r) & (np.abs(rel[:, 1]) < r)
            out[k] = int(np.sum(flat & (rel[:, 2] > -0.01) & (rel[:, 2] < sc.BOWL_HEIGHT + 0.02)))
        return out

    # ---------------------------------------------------------------------------------- rendering
    def _get_renderer(self, segmentation: bool) -> mujoco.Renderer:
        h, w = self.camera_size
        if segmentation:
            if self._seg_renderer is None:
                self._seg_renderer = mujoco.Renderer(self.model, h, w)
                self._seg_renderer.enable_segmentation_rendering()
            return self._seg_renderer
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, h, w)
        return self._renderer

    def render(self, camera: str = "top") -> np.ndarray:
        r = self._get_renderer(False)
        r.update_scene(self.data, camera)
        return r.render()

    def detections(self, camera: str = "top") -> np.ndarray:
        """LP's 6x5 detection rows ``[class_id, ymin, xmin, ymax, xmax]`` from a segmentation render.

        An oracle detector: every visible object gets its box in [0, 1] image coordinates. Each
        object keeps its row for the whole episode (LP's objects first, in scene order; distractors
        fill any free rows with class 0, as LP keeps the box of a low-score detection but zeroes its
        class). A fully hidden object's row is all zeros. Balls and the robot are ignored.
        """
        r = self._get_renderer(True)
        r.update_scene(self.data, camera)
        seg = r.render()
        geom_ids = np.where(seg[:, :, 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[:, :, 0], -1)
        labels = self.geom_to_obj[geom_ids] + 1  # 0 = background / robot / balls
        h, w = labels.shape
        n = len(self.layout.objects) + 1
        # Which rows / columns each object covers, in two bincounts over the label image.
        in_row = np.bincount((np.arange(h)[:, None] * n + labels).ravel(), minlength=h * n).reshape(h, n) > 0
        in_col = np.bincount((np.arange(w)[None, :] * n + labels).ravel(), minlength=w * n).reshape(w, n) > 0
        rows = []
        order = sorted(range(n - 1), key=lambda k: self.layout.objects[k].spec.class_id == 0)
        for k in order:
            ys, xs = np.flatnonzero(in_row[:, k + 1]), np.flatnonzero(in_col[:, k + 1])
            visible = len(ys) > 0
            rows.append([self.layout.objects[k].spec.class_id, ys[0] / h, xs[0] / w, (ys[-1] + 1) / h, (xs[-1] + 1) / w]
                        if visible else [0.0] * 5)
        out = np.zeros((N_DETECTIONS, 5), dtype=np.float32)
        rows = rows[:N_DETECTIONS]
        if rows:
            out[: len(rows)] = rows
        return out

    def close(self) -> None:
        for r in (self._renderer, self._seg_renderer):
            if r is not None:
                r.close()
        self._renderer = self._seg_renderer = None
