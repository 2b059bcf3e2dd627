"""What ASOR photographs, rendered in the tabletop sim instead (read-only use of ``lerobot_lang.envs``).

* Empty observations O_E (dissertation ch. 5, Fig. 5.1: "images contain only the robot"): an
  episode's scene rebuilt from its task spec, every object and ball made invisible (geom alpha 0,
  which MuJoCo skips in colour and segmentation renders), the arm set to each recorded
  ``observation.state`` and rendered.
* The cut-out library: like ASOR's ``objects_grid`` (one photo per object per table cell, so each
  cut-out keeps the perspective of its position; seed-systems-facts §3.2), each catalog object is
  put alone on the table under the centre of each of the 16 grid cells, rendered, and cut out by
  its segmentation mask (the robot hidden).
"""

from __future__ import annotations

import cv2
import mujoco
import numpy as np

from lerobot_lang.augment.compositing import cell_origin
from lerobot_lang.augment.sprites import (
    NUM_CELLS,
    SpriteError,
    SpriteLibrary,
    SpriteObject,
    check_sprite_fits,
    crop_to_alpha,
    transform_premultiplied,
)
from lerobot_lang.envs import scene as sc
from lerobot_lang.envs.sim import TabletopSim
from lerobot_lang.language.catalog import (
    CLUTTER_COLORS,
    CLUTTER_KINDS,
    ObjectSpec,
    all_bowls,
    all_cups,
)

SIM_SOURCE = "sim"
SUPERSAMPLE_SIDE = 64  # sprites of smaller frames are rendered at least this large, then downscaled


def sim_camera(camera_key: str) -> str:
    """``observation.images.top`` -> the sim camera ``top``."""
    return camera_key.rsplit(".", 1)[-1]


def layout_from_spec(spec: dict) -> sc.SceneLayout:
    """The scene of a ``build sim`` episode from its sidecar task spec (objects at their start xy)."""
    objects = [
        sc.PlacedObject(spec=object_spec_of(entry), xy=np.asarray(entry["xy"], dtype=np.float64), index=i)
        for i, entry in enumerate(spec["scene"])
    ]
    return sc.SceneLayout(objects=objects)


def object_spec_of(entry: dict) -> ObjectSpec:
    """The catalog object a task-spec entry (``spec["target"]``, a scene entry) describes."""
    return ObjectSpec(entry["kind"], entry["color"], entry.get("size"), entry.get("shape"))


def sprite_labels(spec: ObjectSpec) -> tuple[str, str]:
    """(object name, colour name) of a catalog object: its name without the colour, and the colour."""
    return "_".join(p for p in (spec.size, spec.shape, spec.kind) if p), spec.color


def render_empty_frames(spec: dict, states: np.ndarray, camera: str, frame_hw: tuple[int, int]) -> np.ndarray:
    """O_E of one episode: (T, H, W, 3) uint8 renders of the arm at ``states`` (T, 7) with no objects."""
    sim = TabletopSim(layout_from_spec(spec), camera_size=frame_hw, cameras=_cameras(camera))
    try:
        _hide(sim.model, _object_geoms(sim))
        frames = np.empty((len(states), *frame_hw, 3), np.uint8)
        for t, state in enumerate(states):
            sim.set_arm(np.asarray(state[:6], np.float64), gripper=float(state[6]))
            frames[t] = sim.render(camera)
        return frames
    finally:
        sim.close()


def render_sim_sprites(camera: str, frame_hw: tuple[int, int]) -> SpriteLibrary:
    """The sim's cut-out library: every catalog object (bowls, cups, clutter shapes) in every grid cell.

    One scene holds the whole catalog (so two renderers serve all objects); each object is shown
    alone, the robot hidden, at >= SUPERSAMPLE_SIDE px, and area-downscaled to the frame, which
    keeps thin parts (ring walls, dumbbell bars) as partial alpha in small frames.
    """
    catalog = all_bowls() + all_cups() + [ObjectSpec(kind, color) for kind in CLUTTER_KINDS for color in CLUTTER_COLORS]
    scale = max(1, int(np.ceil(SUPERSAMPLE_SIDE / min(frame_hw))))
    render_hw = (frame_hw[0] * scale, frame_hw[1] * scale)
    layout = sc.SceneLayout([sc.PlacedObject(spec=spec, xy=np.zeros(2), index=i) for i, spec in enumerate(catalog)])
    sim = TabletopSim(layout, camera_size=render_hw, cameras=_cameras(camera))
    model, data = sim.model, sim.data
    colors = model.geom_rgba.copy()
    _hide(model, np.flatnonzero(model.geom_bodyid != 0))  # the robot and every object
    _pose(model, data)  # the camera pose
    renderer = mujoco.Renderer(model, *render_hw)
    seg_renderer = mujoco.Renderer(model, *render_hw)
    seg_renderer.enable_segmentation_rendering()
    try:
        objects = []
        for k, spec in enumerate(catalog):
            bodies = [sim.obj_bodies[k], *sim.ball_bodies.get(k, [])]
            geoms = np.flatnonzero(np.isin(model.geom_bodyid, bodies))
            model.geom_rgba[geoms] = colors[geoms]
            cells = {cell: _cut_out(sim, renderer, seg_renderer, bodies, geoms, camera, cell, render_hw, frame_hw,
                                    f"sim render of the {spec.name} in cell {cell}")
                     for cell in range(1, NUM_CELLS + 1)}
            _hide(model, geoms)
            object_name, color_name = sprite_labels(spec)
            objects.append(SpriteObject(spec.name, object_name, color_name, cells,
                                        {cell: f"sim:{spec.name}:{cell}" for cell in cells}))
    finally:
        renderer.close()
        seg_renderer.close()
        sim.close()
    return SpriteLibrary(source=SIM_SOURCE, objects=objects)


def _cut_out(sim, renderer, seg_renderer, bodies, geoms, camera, cell, render_hw, frame_hw, where) -> np.ndarray:
    """Move the object (and its balls) under the centre of ``cell``, render it, cut it out by its mask."""
    model, data = sim.model, sim.data
    start = data.qpos.copy()
    target = _cell_on_table(model, data, camera, cell, render_hw)
    for joint in np.flatnonzero(np.isin(model.jnt_bodyid, bodies)):
        adr = model.jnt_qposadr[joint]
        data.qpos[adr: adr + 2] += target
    _pose(model, data)
    renderer.update_scene(data, camera)
    seg_renderer.update_scene(data, camera)
    rgb, seg = renderer.render(), seg_renderer.render()
    data.qpos[:] = start
    mask = (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)) & np.isin(seg[..., 0], geoms)
    if not mask.any():
        raise SpriteError(f"{where}: the object is not visible from camera {camera!r}")
    sprite = crop_to_alpha(np.concatenate([rgb, mask[..., None].astype(np.uint8) * 255], axis=2))
    sprite = _downscale(sprite, render_hw[0] // frame_hw[0])
    check_sprite_fits(sprite, frame_hw, where)
    return sprite


def _pose(model, data) -> None:
    """Body and camera poses only: the catalog overlaps at the origin, so no collision pass (mj_forward)."""
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)


def _cell_on_table(model, data, camera: str, cell: int, frame_hw: tuple[int, int]) -> np.ndarray:
    """Table (x, y) seen at the centre of grid cell ``cell`` (a ray from the camera through the pixel)."""
    h, w = frame_hw
    x0, y0 = cell_origin(cell, frame_hw)
    u, v = x0 + w / 10, y0 + h / 10  # half a pitch from the cell's top-left
    cam = model.camera(camera).id
    focal = (h / 2) / np.tan(np.deg2rad(model.cam_fovy[cam]) / 2)
    ray = data.cam_xmat[cam].reshape(3, 3) @ np.array([(u - w / 2) / focal, -(v - h / 2) / focal, -1.0])
    origin = data.cam_xpos[cam]
    return (origin - ray * origin[2] / ray[2])[:2]


def _downscale(rgba: np.ndarray, scale: int) -> np.ndarray:
    """Area-average an RGBA sprite by ``1/scale`` (thin parts keep a partial alpha)."""
    if scale == 1:
        return rgba
    size = (max(1, round(rgba.shape[1] / scale)), max(1, round(rgba.shape[0] / scale)))
    return transform_premultiplied(rgba, lambda img: cv2.resize(img, size, interpolation=cv2.INTER_AREA))


def _object_geoms(sim: TabletopSim) -> np.ndarray:
    bodies = list(sim.obj_bodies) + [b for balls in sim.ball_bodies.values() for b in balls]
    return np.flatnonzero(np.isin(sim.model.geom_bodyid, bodies))


def _hide(model, geoms: np.ndarray) -> None:
    model.geom_rgba[geoms, 3] = 0.0


def _cameras(camera: str) -> tuple[str, ...]:
    return ("top", "front") if camera == "front" else ("top",)
