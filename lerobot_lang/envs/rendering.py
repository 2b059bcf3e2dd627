"""Offscreen RGB and segmentation frames of the tabletop scenes, in one GL context per thread.

``mujoco.Renderer`` opens a GL context and builds MuJoCo's rendering context for every model: 0.17 s
on the 2-core CPU (llvmpipe), twice per episode (RGB and segmentation), as the env compiles a new
model at every reset. Here the GL context, and what llvmpipe compiles in it, lasts as long as the
thread; a model only gets its own ``MjrContext`` and ``MjvScene`` (about 5 ms). The frames are the
ones ``mujoco.Renderer`` makes: the same default ``MjvOption``, scene and calls.
"""

from __future__ import annotations

import threading

import mujoco
import numpy as np

_THREAD = threading.local()


def _gl_context(width: int, height: int) -> mujoco.GLContext:
    """This thread's GL context (made current); MuJoCo draws into its own offscreen buffer anyway."""
    if getattr(_THREAD, "context", None) is None:
        _THREAD.context = mujoco.GLContext(width, height)
    _THREAD.context.make_current()
    return _THREAD.context


class SceneRenderer:
    """The frames of one model's cameras at ``height`` x ``width`` px (the model's offscreen buffer size)."""

    def __init__(self, model: mujoco.MjModel, height: int, width: int):
        self.model = model
        self._gl = _gl_context(width, height)
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        self._scene = mujoco.MjvScene(model, maxgeom=max(1000, 2 * (model.ngeom + model.nsite)))
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._rect = mujoco.MjrRect(0, 0, width, height)

    def rgb(self, data: mujoco.MjData, camera: int) -> np.ndarray:
        """(h, w, 3) uint8: the camera's frame."""
        return self._draw(data, camera, segmentation=False)

    def geom_ids(self, data: mujoco.MjData, camera: int) -> np.ndarray:
        """(h, w) int: the geom each pixel shows (-1: none, or a site)."""
        image = self._draw(data, camera, segmentation=True).astype(np.int64)
        segment = image[..., 0] + (image[..., 1] << 8) + (image[..., 2] << 16)  # 0: background, else index + 1
        return self._scene_geoms()[segment]

    def _scene_geoms(self) -> np.ndarray:
        """-1, then the geom of each scene element: the visible geoms in id order where the scene holds just
        them (what ``mjv_updateScene`` adds first), else read off the scene."""
        m = self.model
        visible = np.flatnonzero((self._option.geomgroup[np.clip(m.geom_group, 0, 5)] > 0) & (m.geom_rgba[:, 3] > 0))
        if visible.size == self._scene.ngeom:
            return np.concatenate([[-1], visible])
        return np.array([-1] + [g.objid if g.objtype == mujoco.mjtObj.mjOBJ_GEOM else -1
                                for g in self._scene.geoms[: self._scene.ngeom]], dtype=np.int64)

    def _draw(self, data: mujoco.MjData, camera: int, segmentation: bool) -> np.ndarray:
        self._gl.make_current()
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._context)
        self._camera.fixedcamid = camera
        mujoco.mjv_updateScene(self.model, data, self._option, None, self._camera, mujoco.mjtCatBit.mjCAT_ALL.value,
                               self._scene)
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = self._scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = segmentation
        mujoco.mjr_render(self._rect, self._scene, self._context)
        out = np.empty((self._rect.height, self._rect.width, 3), dtype=np.uint8)
        mujoco.mjr_readPixels(out, None, self._rect, self._context)
        return out[::-1].copy()  # GL's rows run bottom-up

    def close(self) -> None:
        if self._context is not None:
            self._gl.make_current()
            self._context.free()
            self._context = None
