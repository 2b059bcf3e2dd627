"""Detection boxes from geometry (``lerobot_lang.envs.boxes``) against the segmentation render they replace."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from lerobot_lang.envs import LangTabletopEnv, Protocol
from lerobot_lang.envs.boxes import GeometricBoxes, geom_vertices
from lerobot_lang.envs.expert import ExpertController

SIZE = 64
EPISODES = [  # (task, seed, protocol): LP's tasks, plus the protocols that move, hide or add objects
    ("pick_pour", 0, {}),
    ("pick_pour", 1, {}),
    ("pick_pour", 2, {"clutter": 2}),
    ("pick_pour", 3, {"interjection": True}),
    ("pick", 4, {"disturbance": "knock"}),
    ("pick", 5, {"visual_distractor": True}),
    ("pour", 6, {}),
    ("push", 7, {"clutter": 1}),
    ("pick_pour", 8, {}),
    ("push", 9, {}),
    ("pick_pour", 3141116543, {}),  # the cup is carried partly out of the picture
]


def expert_frames(task: str, seed: int, protocol: dict):
    """The camera-less sim after every step of the scripted expert's episode."""
    env = LangTabletopEnv(task, camera_size=(SIZE, SIZE), cameras=(), protocol=Protocol(**protocol),
                          terminate_on_success=False)
    env.reset(seed=seed)
    expert = ExpertController(env)
    try:
        while not expert.done:
            env.step(expert.act()[0])
            yield env.sim
    finally:
        env.close()


def pixel_error(rows: np.ndarray, reference: np.ndarray) -> float:
    """Largest box-edge difference in pixels; rows must name the same classes (a hidden object: zeros)."""
    np.testing.assert_array_equal(rows[:, 0], reference[:, 0])
    return float(np.abs(rows[:, 1:] - reference[:, 1:]).max() * SIZE)


def test_geometric_boxes_match_the_segmentation_render_on_1000_expert_frames():
    frames = fallbacks = exact = 0
    for task, seed, protocol in EPISODES:
        for sim in expert_frames(task, seed, protocol):
            segmentation = sim.detections(method="segmentation")
            geometric, auto = sim.geometric_detections(), sim.detections()
            frames += 1
            assert pixel_error(auto, segmentation) <= 1, (task, seed, frames)
            if geometric is None:
                fallbacks += 1
                continue
            np.testing.assert_array_equal(geometric, auto)
            assert pixel_error(geometric, segmentation) <= 1, (task, seed, frames)
            exact += np.array_equal(geometric, segmentation)
    share = fallbacks / frames
    print(f"{frames} frames: {share:.1%} rendered boxes, geometric boxes exact on {exact / (frames - fallbacks):.1%}")
    assert frames >= 1000 and share < 0.4


def test_unknown_detection_method_is_refused():
    env = LangTabletopEnv("pick", camera_size=(SIZE, SIZE), cameras=())
    env.reset(seed=0)
    with pytest.raises(ValueError, match="method must be"):
        env.sim.detections(method="oracle")
    env.close()


SCENE = """
<mujoco>
  <visual><global offwidth="96" offheight="64"/><quality numslices="12" numstacks="6"/></visual>
  <asset><mesh name="tetra" vertex="0 0 0  0.12 0 0  0 0.12 0  0 0 0.12"/></asset>
  <worldbody>
    <geom type="plane" size="2 2 0.1"/>
    <camera name="cam" pos="0 0 1.4" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <body pos="-0.3 0.15 0.05" euler="0.3 0.2 0.5"><geom type="box" size="0.06 0.03 0.04"/></body>
    <body pos="0 0.2 0.06" euler="1.2 0 0"><geom type="cylinder" size="0.05 0.04"/></body>
    <body pos="0.3 0.15 0.05" euler="0.4 1.1 0"><geom type="capsule" size="0.03 0.07"/></body>
    <body pos="-0.3 -0.2 0.05"><geom type="sphere" size="0.05"/></body>
    <body pos="0 -0.2 0.05" euler="0 0.5 0.7"><geom type="ellipsoid" size="0.08 0.04 0.03"/></body>
    <body pos="0.3 -0.2 0.02" euler="0.2 0.3 0.4"><geom type="mesh" mesh="tetra"/></body>
    <body pos="0.85 0 0.05"><geom type="box" size="0.1 0.1 0.05"/></body>
    <body pos="-0.21 0.15 0.4"><geom type="capsule" size="0.012 0.1" euler="1.57 0 0" rgba="1 0 0 1"/></body>
  </worldbody>
</mujoco>
"""


def test_every_geom_type_and_the_image_border_match_the_segmentation_render():
    model = mujoco.MjModel.from_xml_string(SCENE)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    objects = np.arange(1, 8)  # the bodies of the box, cylinder, capsule, sphere, ellipsoid, mesh, cut box
    boxes = GeometricBoxes(model, objects, (64, 96)).pixel_boxes(data, model.camera("cam").id)
    with mujoco.Renderer(model, 64, 96) as renderer:
        renderer.enable_segmentation_rendering()
        renderer.update_scene(data, "cam")
        seg = renderer.render()
    body = np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), model.geom_bodyid[seg[..., 0]], -1)
    for k, b in enumerate(objects):
        rows, cols = np.nonzero(body == b)
        assert boxes.seen[k] and rows.size
        if k not in boxes.unsettled:
            assert np.abs(boxes.boxes[k] - [rows.min(), cols.min(), rows.max() + 1, cols.max() + 1]).max() <= 1, k
    y0, x0, y1, x1 = boxes.boxes[0]
    assert (body[y0:y1, x0:x1] == 8).any()  # the red capsule hides a corner of the first box
    assert boxes.boxes[6, 3] == 96  # the box cut by the image's right edge ends there
    assert boxes.needed_geoms[model.geom_bodyid == 8].any() == bool(boxes.unsettled.size)  # the red capsule


def test_vertices_follow_the_renderers_tessellation():
    model = mujoco.MjModel.from_xml_string(SCENE)
    slices, stacks = model.vis.quality.numslices, model.vis.quality.numstacks
    counts = [len(geom_vertices(model, g)) for g in range(1, 7)]
    sphere = slices * (stacks - 1) + 2
    assert counts == [8, 2 * slices, 2 * sphere, sphere, sphere, 4]
    np.testing.assert_allclose(np.linalg.norm(geom_vertices(model, 4), axis=1), 0.05)
    with pytest.raises(ValueError, match="PLANE"):
        geom_vertices(model, 0)
