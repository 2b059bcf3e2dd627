"""The tabletop scene, built in code as MJCF: a UR5-like arm, a parallel gripper, LP's objects.

Frame: the robot base is at the origin on the table top (z = 0), as in LanguagePolicies' scene
where object positions are given in the robot frame. The arm uses the UR5's link lengths
(shoulder 0.089159, shoulder offset 0.13585, elbow offset 0.1197, upper arm 0.425, forearm
0.39225, wrist offsets 0.093 / 0.09465, flange 0.0823) made of capsules and cylinders, no meshes.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from lerobot_lang.language.catalog import (
    CLUTTER_COLORS,
    CLUTTER_KINDS,
    RGBA,
    ObjectSpec,
    sample_lp_objects,
)

ARM_JOINTS = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")
TIMESTEP = 0.005  # s; 10 physics steps per 20 Hz control step
FINGER_TRAVEL = 0.05  # m per finger; 0.10 m opening, cups are 0.07 m wide
CUP_RADIUS, CUP_HEIGHT = 0.035, 0.11
BALL_RADIUS = 0.009
BALLS_PER_CUP = 8
BOWL_RADIUS = {"small": 0.065, "large": 0.09}  # round bowls; square bowls use the same half-width
BOWL_HEIGHT = 0.045
TABLE_HALF = 1.2
# LP samples object (x, y) uniformly in [-0.9, 0.35]^2 with 0.5 <= r <= 0.9 m, >= 0.25 m apart, not in
# the x>0 & y>0 quadrant (collect_data.py, facts §1.7). LP's extra rotated-frame band test
# ("r_py <= 0.075 after a -45 deg rotation") is not recoverable from the facts and is not used.
XY_RANGE = (-0.9, 0.35)
RADIUS_RANGE = (0.5, 0.9)
MIN_SEPARATION = 0.25
TOP_CAMERA_POS = (-0.275, -0.275, 1.9)
TOP_CAMERA_FOVY = 42.0

# Collision layers (contype bit, conaffinity = the layers it touches). Keeping bowl and cup walls
# off the table and off each other keeps the contact count, and so the step time, small.
_TABLE, _BASE, _WALL, _BALL, _ROBOT = 1, 2, 4, 8, 16
_TOUCHES = {
    _TABLE: _BASE | _BALL | _ROBOT,
    _BASE: _TABLE | _BASE | _BALL | _ROBOT,
    _WALL: _BALL | _ROBOT,
    _BALL: _TABLE | _BASE | _WALL | _BALL,
    _ROBOT: _TABLE | _BASE | _WALL,
}


def _layer(bit: int) -> str:
    # Object bases slide rather than tip when pushed (friction 0.5 against the table's 1.0).
    friction = ' friction="0.5 0.005 0.0001"' if bit == _BASE else ""
    return f'contype="{bit}" conaffinity="{_TOUCHES[bit]}"{friction}'


NO_COLLISION = 'contype="0" conaffinity="0"'


@dataclass
class PlacedObject:
    """An object of the scene with its pose on the table."""

    spec: ObjectSpec
    xy: np.ndarray
    yaw: float = 0.0
    index: int = 0

    @property
    def body(self) -> str:
        return f"obj{self.index}"


@dataclass
class SceneLayout:
    """What reset() samples: the objects and their poses, plus the protocol's visual changes."""

    objects: list[PlacedObject]
    light_dir: tuple[float, float, float] = (0.0, 0.0, -1.0)
    light_rgb: tuple[float, float, float] = (0.8, 0.8, 0.8)
    extra: dict = field(default_factory=dict)

    @property
    def specs(self) -> list[ObjectSpec]:
        return [o.spec for o in self.objects]


def footprint_radius(spec: ObjectSpec) -> float:
    """Radius of the object's footprint on the table (m)."""
    if spec.kind == "cup":
        return CUP_RADIUS
    if spec.kind == "bowl":
        return BOWL_RADIUS[spec.size] * (np.sqrt(2) if spec.shape == "square" else 1.0)
    return 0.09


def _fmt(v) -> str:
    return " ".join(f"{float(x):.6g}" for x in np.atleast_1d(v))


def sample_positions(rng: np.random.Generator, n: int, taken: list[np.ndarray] | None = None,
                     max_tries: int = 5000) -> list[np.ndarray]:
    """Rejection-sample n table positions with LP's distance rules."""
    points = list(taken or [])
    out = []
    for _ in range(max_tries):
        if len(out) == n:
            break
        p = rng.uniform(*XY_RANGE, size=2)
        r = float(np.hypot(*p))
        if not RADIUS_RANGE[0] <= r <= RADIUS_RANGE[1] or (p[0] > 0 and p[1] > 0):
            continue
        if any(np.linalg.norm(p - q) < MIN_SEPARATION for q in points):
            continue
        points.append(p)
        out.append(p)
    if len(out) < n:
        raise RuntimeError(f"could not place {n} objects with LP's distance rules")
    return out


def sample_layout(rng: np.random.Generator, clutter: int = 0, illumination: bool = False,
                  visual_distractor: bool = False) -> SceneLayout:
    """LP's scene draw (1-2 cups, n_bowls in [n_cups, 4]) plus ``clutter`` distractor shapes."""
    specs = sample_lp_objects(rng)
    specs = [specs[i] for i in rng.permutation(len(specs))]  # detection slots must not reveal the type
    specs += [ObjectSpec(str(rng.choice(CLUTTER_KINDS)), str(rng.choice(CLUTTER_COLORS))) for _ in range(clutter)]
    positions = sample_positions(rng, len(specs))
    objects = []
    for i, (spec, xy) in enumerate(zip(specs, positions, strict=True)):
        # LP: square bowls get a random yaw in +-pi/4; we give clutter a random yaw too.
        yaw = float(rng.uniform(-np.pi / 4, np.pi / 4)) if spec.shape == "square" or spec.kind in CLUTTER_KINDS else 0.0
        objects.append(PlacedObject(spec=spec, xy=xy, yaw=yaw, index=i))
    layout = SceneLayout(objects=objects)
    if illumination:
        d = rng.normal(size=3)
        d[2] = -abs(d[2]) - 0.5
        layout.light_dir = tuple(d / np.linalg.norm(d))
        layout.light_rgb = tuple(rng.uniform(0.3, 1.0, size=3))
    if visual_distractor:
        layout.extra["gorilla"] = sample_gorilla_path(rng)
    return layout


GORILLA_HALF = (0.07, 0.07, 0.1)  # m: the visual distractor box
GORILLA_Z = 0.45  # m above the table: under the top camera, above the cups the arm lifts


def sample_gorilla_path(rng: np.random.Generator) -> dict:
    """A straight crossing of the top camera's view (TFA's "gorilla" test): from one side of the
    workspace to the opposite one, starting at step 3-20 and lasting 30-50 steps (a pick takes the expert about 50)."""
    angle = rng.uniform(0, 2 * np.pi)
    centre = np.array([-0.3, -0.3]) + rng.uniform(-0.15, 0.15, size=2)
    half = 0.75 * np.array([np.cos(angle), np.sin(angle)])
    return {"start": (centre - half).tolist(), "end": (centre + half).tolist(),
            "t0": int(rng.integers(3, 21)), "steps": int(rng.integers(30, 51))}


def gorilla_position(path: dict, t: int) -> np.ndarray:
    """Where the distractor is at step ``t``: on its crossing, else parked far out of view."""
    s = (t - path["t0"]) / path["steps"]
    if not 0.0 <= s <= 1.0:
        return np.array([6.0, 6.0, GORILLA_Z])
    xy = (1 - s) * np.asarray(path["start"]) + s * np.asarray(path["end"])
    return np.array([xy[0], xy[1], GORILLA_Z])


def _gorilla_xml() -> str:
    # contype/conaffinity 0: no collision at all, so it can only occlude, never touch the task.
    return (f'<body name="gorilla" mocap="true" pos="6 6 {GORILLA_Z}">'
            f'<geom name="gorilla" type="box" size="{_fmt(GORILLA_HALF)}" material="gorilla" contype="0" conaffinity="0"/>'
            '</body>')


# ----------------------------------------------------------------------------------------------
# MJCF pieces


def _arm_xml() -> str:
    """UR5-like chain; joint axes follow the UR convention (pan about z, lift/elbow/wrist1 about y)."""
    link = f'rgba="0.7 0.72 0.75 1" {NO_COLLISION}'
    joint_opts = 'damping="2" armature="0.1"'
    return f"""
    <body name="base" pos="0 0 0">
      <geom type="cylinder" size="0.075 0.04" pos="0 0 0.04" rgba="0.2 0.2 0.22 1" {NO_COLLISION}/>
      <body name="shoulder_link" pos="0 0 0.089159" gravcomp="1">
        <inertial pos="0 0 0" mass="3.7" diaginertia="0.0103 0.0103 0.0067"/>
        <joint name="shoulder_pan" axis="0 0 1" range="-6.2832 6.2832" {joint_opts}/>
        <geom type="cylinder" size="0.06 0.06" {link}/>
        <body name="upper_arm_link" pos="0 0.13585 0" gravcomp="1">
          <inertial pos="0 0 0.2125" mass="8.39" diaginertia="0.134 0.134 0.0151"/>
          <joint name="shoulder_lift" axis="0 1 0" range="-6.2832 6.2832" {joint_opts}/>
          <geom type="cylinder" size="0.06 0.06" euler="1.5708 0 0" {link}/>
          <geom type="capsule" fromto="0 0 0 0 0 0.425" size="0.045" {link}/>
          <body name="forearm_link" pos="0 -0.1197 0.425" gravcomp="1">
            <inertial pos="0 0 0.196" mass="2.27" diaginertia="0.031 0.031 0.004"/>
            <joint name="elbow" axis="0 1 0" range="-3.1416 3.1416" {joint_opts}/>
            <geom type="cylinder" size="0.05 0.05" euler="1.5708 0 0" {link}/>
            <geom type="capsule" fromto="0 0 0 0 0 0.39225" size="0.038" {link}/>
            <body name="wrist_1_link" pos="0 0 0.39225" gravcomp="1">
              <inertial pos="0 0.093 0" mass="1.22" diaginertia="0.0026 0.0026 0.0022"/>
              <joint name="wrist_1" axis="0 1 0" range="-6.2832 6.2832" {joint_opts}/>
              <geom type="cylinder" size="0.04 0.05" euler="1.5708 0 0" pos="0 0.045 0" {link}/>
              <body name="wrist_2_link" pos="0 0.093 0" gravcomp="1">
                <inertial pos="0 0 0.09465" mass="1.22" diaginertia="0.0026 0.0026 0.0022"/>
                <joint name="wrist_2" axis="0 0 1" range="-6.2832 6.2832" {joint_opts}/>
                <geom type="cylinder" size="0.04 0.045" pos="0 0 0.05" {link}/>
                <body name="wrist_3_link" pos="0 0 0.09465" gravcomp="1">
                  <inertial pos="0 0.07 0" mass="0.19" diaginertia="0.0002 0.0002 0.0002"/>
                  <joint name="wrist_3" axis="0 1 0" range="-6.2832 6.2832" {joint_opts}/>
                  <geom type="cylinder" size="0.038 0.04" euler="1.5708 0 0" pos="0 0.04 0" rgba="0.3 0.3 0.32 1" {NO_COLLISION}/>
                  {_gripper_xml()}
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>"""


def _gripper_xml() -> str:
    """Parallel gripper on the flange. The tool axis is the wrist-3 link's +y; fingers slide along x.

    The ``tcp`` site sits between the finger pads; its z axis is the approach direction and its x
    axis the closing direction.
    """
    finger = f'type="box" size="0.008 0.01 0.055" friction="1.5 0.02 0.001" rgba="0.15 0.15 0.15 1" {_layer(_ROBOT)}'
    return f"""
                  <body name="gripper" pos="0 0.0823 0" gravcomp="1">
                    <inertial pos="0 0.03 0" mass="0.5" diaginertia="0.0005 0.0005 0.0005"/>
                    <geom type="box" size="0.065 0.02 0.025" pos="0 0.02 0" rgba="0.25 0.25 0.27 1" {_layer(_ROBOT)}/>
                    <site name="tcp" pos="0 0.115 0" zaxis="0 1 0" size="0.005" rgba="1 0 0 0"/>
                    <body name="finger_left" pos="0 0.075 0" gravcomp="1">
                      <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
                      <joint name="finger_left" type="slide" axis="1 0 0" range="0 {FINGER_TRAVEL}" damping="5"/>
                      <geom {finger} pos="{-FINGER_TRAVEL - 0.008:.4f} 0.02 0" euler="1.5708 0 0"/>
                    </body>
                    <body name="finger_right" pos="0 0.075 0" gravcomp="1">
                      <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
                      <joint name="finger_right" type="slide" axis="-1 0 0" range="0 {FINGER_TRAVEL}" damping="5"/>
                      <geom {finger} pos="{FINGER_TRAVEL + 0.008:.4f} 0.02 0" euler="1.5708 0 0"/>
                    </body>
                  </body>"""


def _ring_walls(radius: float, height: float, n: int, thickness: float, rgba: str, z0: float) -> str:
    """n boxes on a circle: the wall of a cup or a round bowl (MuJoCo has no hollow primitive)."""
    half_len = radius * np.tan(np.pi / n) + thickness
    out = []
    for k in range(n):
        a = 2 * np.pi * k / n
        out.append(
            f'<geom type="box" size="{thickness:.4f} {half_len:.4f} {height / 2:.4f}" '
            f'pos="{_fmt([radius * np.cos(a), radius * np.sin(a), z0 + height / 2])}" euler="0 0 {a:.5f}" {rgba}/>'
        )
    return "\n".join(out)


def _square_walls(half: float, height: float, thickness: float, rgba: str, z0: float) -> str:
    out = []
    for k in range(4):
        a = np.pi / 2 * k
        out.append(
            f'<geom type="box" size="{thickness:.4f} {half + thickness:.4f} {height / 2:.4f}" '
            f'pos="{_fmt([half * np.cos(a), half * np.sin(a), z0 + height / 2])}" euler="0 0 {a:.5f}" {rgba}/>'
        )
    return "\n".join(out)


def _object_xml(obj: PlacedObject) -> str:
    spec = obj.spec
    rgba = f'rgba="{_fmt(RGBA[spec.color])}"'
    pos = _fmt([obj.xy[0], obj.xy[1], 0.0])
    head = f'<body name="{obj.body}" pos="{pos}" euler="0 0 {obj.yaw:.5f}"><freejoint name="{obj.body}_free"/>'
    if spec.kind == "cup":
        geoms = (
            f'<geom type="cylinder" size="{CUP_RADIUS:.4f} 0.004" pos="0 0 0.004" mass="0.05" {rgba} {_layer(_BASE)}/>'
            + _ring_walls(CUP_RADIUS - 0.003, CUP_HEIGHT, 10, 0.003, f'{rgba} mass="0.01" {_layer(_WALL)}', 0.0)
        )
    elif spec.kind == "bowl":
        r = BOWL_RADIUS[spec.size]
        wall = f'{rgba} mass="0.02" {_layer(_WALL)}'
        base = f'mass="0.1" {rgba} {_layer(_BASE)}'
        if spec.shape == "round":
            geoms = (f'<geom type="cylinder" size="{r:.4f} 0.004" pos="0 0 0.004" {base}/>'
                     + _ring_walls(r, BOWL_HEIGHT, 14, 0.004, wall, 0.0))
        else:
            geoms = (f'<geom type="box" size="{r:.4f} {r:.4f} 0.004" pos="0 0 0.004" {base}/>'
                     + _square_walls(r, BOWL_HEIGHT, 0.004, wall, 0.0))
    else:
        geoms = _clutter_geoms(spec.kind, f"{rgba} {_layer(_BASE)}")
    return f"{head}\n{geoms}\n</body>"


def _clutter_geoms(kind: str, rgba: str) -> str:
    if kind == "plate":
        return f'<geom type="cylinder" size="0.09 0.008" pos="0 0 0.008" mass="0.2" {rgba}/>'
    if kind == "box":
        return f'<geom type="box" size="0.04 0.05 0.04" pos="0 0 0.04" mass="0.2" {rgba}/>'
    if kind == "ring":
        pts = [(0.055 * np.cos(a), 0.055 * np.sin(a)) for a in np.linspace(0, 2 * np.pi, 7)]
        return "".join(f'<geom type="capsule" fromto="{_fmt([*p, 0.012, *q, 0.012])}" size="0.012" mass="0.03" {rgba}/>'
                       for p, q in itertools.pairwise(pts))
    if kind == "dumbbell":
        return (f'<geom type="capsule" fromto="-0.06 0 0.02 0.06 0 0.02" size="0.012" mass="0.1" {rgba}/>'
                f'<geom type="sphere" size="0.028" pos="-0.07 0 0.028" mass="0.1" {rgba}/>'
                f'<geom type="sphere" size="0.028" pos="0.07 0 0.028" mass="0.1" {rgba}/>')
    raise ValueError(f"unknown clutter kind {kind!r}")


def _balls_xml(cup: PlacedObject) -> str:
    """BALLS_PER_CUP small balls stacked inside a cup (two layers of four)."""
    out = []
    for k in range(BALLS_PER_CUP):
        layer, slot = divmod(k, 4)
        a = np.pi / 2 * slot + layer * np.pi / 4
        p = [cup.xy[0] + 0.014 * np.cos(a), cup.xy[1] + 0.014 * np.sin(a), 0.02 + layer * 0.021]
        out.append(
            f'<body name="ball_{cup.index}_{k}" pos="{_fmt(p)}"><freejoint/>'
            f'<geom type="sphere" size="{BALL_RADIUS}" mass="0.004" rgba="0.95 0.95 0.95 1" '
            f'friction="0.8 0.005 0.002" condim="6" solref="0.01 2" {_layer(_BALL)}/></body>'
        )
    return "\n".join(out)


def build_mjcf(layout: SceneLayout, camera_size: tuple[int, int] = (128, 128), front_camera: bool = False) -> str:
    """The whole scene as an MJCF string. Shadows and multisampling are off (≈1 ms / frame on CPU)."""
    h, w = camera_size
    objects = "\n".join(_object_xml(o) for o in layout.objects)
    gorilla = _gorilla_xml() if "gorilla" in layout.extra else ""
    balls = "\n".join(_balls_xml(o) for o in layout.objects if o.spec.kind == "cup")
    front = ('<camera name="front" pos="0.55 -1.35 0.95" xyaxes="0.85 0.53 0 -0.2 0.32 0.93" fovy="50"/>'
             if front_camera else "")
    # Grasp assist: a weld per cup, switched on by the env only while the fingers squeeze that cup.
    welds = "\n".join(f'<weld name="grasp_{o.body}" body1="gripper" body2="{o.body}" active="false" solref="0.01 1"/>'
                      for o in layout.objects if o.spec.kind == "cup")
    # Position servos, about critically damped for each joint's inertia (the light wrists need less kv).
    gains = {"shoulder_pan": (3000, 150), "shoulder_lift": (3000, 150), "elbow": (3000, 150),
             "wrist_1": (1500, 40), "wrist_2": (1500, 40), "wrist_3": (1500, 25)}
    actuators = "\n".join(f'<position name="{j}" joint="{j}" kp="{kp}" kv="{kv}" forcerange="-300 300"/>'
                           for j, (kp, kv) in gains.items())
    return f"""<mujoco model="lang_tabletop">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{TIMESTEP}" integrator="implicitfast"/>
  <visual>
    <quality shadowsize="0" offsamples="0" numslices="12" numstacks="6" numquads="1"/>
    <global offwidth="{w}" offheight="{h}"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.4 0.4 0.4" specular="0 0 0"/>
  </visual>
  <default><geom solimp="0.95 0.99 0.001" solref="0.004 1"/></default>
  <asset>
    <texture name="gorilla" type="2d" builtin="checker" rgb1="0.1 0.1 0.1" rgb2="0.95 0.55 0.1" width="32" height="32"/>
    <material name="gorilla" texture="gorilla" texrepeat="2 2"/>
  </asset>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 3" dir="{_fmt(layout.light_dir)}" diffuse="{_fmt(layout.light_rgb)}" castshadow="false"/>
    <geom name="table" type="plane" size="{TABLE_HALF} {TABLE_HALF} 0.05" rgba="0.62 0.5 0.38 1" {_layer(_TABLE)}/>
    <camera name="top" pos="{_fmt(TOP_CAMERA_POS)}" xyaxes="1 0 0 0 1 0" fovy="{TOP_CAMERA_FOVY}"/>
    {front}
    {_arm_xml()}
    {objects}
    {balls}
    {gorilla}
  </worldbody>
  <equality>
    {welds}
  </equality>
  <actuator>
    {actuators}
    <position name="gripper_left" joint="finger_left" kp="300" kv="10" forcerange="-40 40" ctrlrange="0 {FINGER_TRAVEL}"/>
    <position name="gripper_right" joint="finger_right" kp="300" kv="10" forcerange="-40 40" ctrlrange="0 {FINGER_TRAVEL}"/>
  </actuator>
</mujoco>"""
