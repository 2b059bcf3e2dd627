"""ERS scenes: a cup on a table, 1-9 cuboid obstacles, and our arm on a mobile base at grid points.

Abolghasemi (seed 001, ch. 3) places a target cup at p(0, 0) and surrounds it with 1 to 9 cuboids
"with random size and pose": dimensions 10-35 cm, distance to the target 10-100 cm. We read the
distance as the one from the cup's centre to the nearest point of the obstacle's footprint (so no
obstacle overlaps the cup) and sample it by rejection. The arm is the project's UR5-like arm
(``lerobot_lang.envs.scene._arm_xml``), mounted at table height on a mobile base whose orientation
is fixed (world-aligned); the user only translates it, so the base visits the points of a
20 x 20 grid around the cup. The base's pedestal (the arm's base cylinder) collides with obstacles
and the cup; the links and gripper collide with the table, the obstacles and the cup. Self-collision
is not checked.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

GRID_N = 20
GRID_HALF = 1.0  # m: the grid covers [-1, 1]^2 around the cup
OBSTACLE_SIZE = (0.10, 0.35)  # m, each edge (seed ch. 3)
OBSTACLE_DISTANCE = (0.10, 1.00)  # m, cup centre to the obstacle's footprint (seed ch. 3)
OBSTACLE_COUNT = (1, 9)
CUP_RADIUS, CUP_HEIGHT = 0.035, 0.11  # as lerobot_lang.envs.scene

# Collision bits: robot links, the base pedestal; the environment only receives (conaffinity).
ROBOT_BIT, PEDESTAL_BIT = 1, 2


@dataclass(frozen=True)
class Obstacle:
    """A cuboid standing on the table: footprint centre (x, y), full size (sx, sy, sz) in m, yaw in rad."""

    x: float
    y: float
    sx: float
    sy: float
    sz: float
    yaw: float

    @property
    def volume(self) -> float:
        return self.sx * self.sy * self.sz

    def corners(self) -> np.ndarray:
        """The footprint's 4 corners (4, 2), counter-clockwise."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        local = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * [self.sx / 2, self.sy / 2]
        return local @ np.array([[c, s], [-s, c]]) + [self.x, self.y]


@dataclass(frozen=True)
class ErsScene:
    """One scene: its seed and obstacles; the cup is at the origin."""

    seed: int
    obstacles: tuple[Obstacle, ...]

    def to_array(self) -> np.ndarray:
        return np.array([[o.x, o.y, o.sx, o.sy, o.sz, o.yaw] for o in self.obstacles], dtype=np.float64).reshape(-1, 6)

    @staticmethod
    def from_array(seed: int, rows: np.ndarray) -> ErsScene:
        return ErsScene(seed=int(seed), obstacles=tuple(Obstacle(*map(float, r)) for r in np.asarray(rows).reshape(-1, 6)))

    def with_obstacles(self, obstacles) -> ErsScene:
        return ErsScene(seed=self.seed, obstacles=tuple(obstacles))

    def as_dict(self) -> dict:
        return {"seed": self.seed, "obstacles": [asdict(o) for o in self.obstacles]}


def grid_points(n: int = GRID_N, half: float = GRID_HALF) -> np.ndarray:
    """The base positions (n*n, 2), row-major with y the row: point k is (xs[k % n], ys[k // n])."""
    xs = np.linspace(-half, half, n)
    gx, gy = np.meshgrid(xs, xs)
    return np.stack([gx.ravel(), gy.ravel()], axis=1)


def point_to_polygon_distance(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Euclidean distance (m) from each point (k, 2) to a convex polygon (m, 2); 0 inside."""
    points = np.atleast_2d(points)
    d = np.full(len(points), np.inf)
    inside = np.ones(len(points), dtype=bool)
    for a, b in zip(polygon, np.roll(polygon, -1, axis=0), strict=True):
        ab = b - a
        t = np.clip(((points - a) @ ab) / (ab @ ab), 0.0, 1.0)
        d = np.minimum(d, np.linalg.norm(points - (a + t[:, None] * ab), axis=1))
        inside &= (ab[0] * (points[:, 1] - a[1]) - ab[1] * (points[:, 0] - a[0])) >= 0
    return np.where(inside, 0.0, d)


def sample_obstacle(rng: np.random.Generator) -> Obstacle:
    """One cuboid of random size and yaw whose footprint lies 10-100 cm from the cup's centre."""
    while True:
        size = rng.uniform(*OBSTACLE_SIZE, size=3)
        yaw = float(rng.uniform(-np.pi, np.pi))
        r = rng.uniform(OBSTACLE_DISTANCE[0], OBSTACLE_DISTANCE[1] + np.hypot(*size[:2]) / 2)
        a = rng.uniform(-np.pi, np.pi)
        obstacle = Obstacle(float(r * np.cos(a)), float(r * np.sin(a)), *map(float, size), yaw)
        distance = point_to_polygon_distance(np.zeros((1, 2)), obstacle.corners())[0]
        if OBSTACLE_DISTANCE[0] <= distance <= OBSTACLE_DISTANCE[1]:
            return obstacle


def sample_scene(seed: int, n_obstacles: int | None = None) -> ErsScene:
    """A seeded scene with ``n_obstacles`` obstacles (drawn in 1-9 when None)."""
    rng = np.random.default_rng(seed)
    if n_obstacles is None:
        n_obstacles = int(rng.integers(OBSTACLE_COUNT[0], OBSTACLE_COUNT[1] + 1))
    return ErsScene(seed=seed, obstacles=tuple(sample_obstacle(rng) for _ in range(n_obstacles)))


def _fmt(values) -> str:
    return " ".join(f"{float(v):.6g}" for v in values)


def scene_mjcf(scene: ErsScene) -> str:
    """The scene's MJCF: table plane, cup (a solid cylinder), obstacles and the project's arm at the origin."""
    from lerobot_lang.envs.scene import _arm_xml

    receive_all = f'contype="0" conaffinity="{ROBOT_BIT | PEDESTAL_BIT}"'
    boxes = "\n".join(
        f'<geom name="obstacle{i}" type="box" size="{_fmt([o.sx / 2, o.sy / 2, o.sz / 2])}" '
        f'pos="{_fmt([o.x, o.y, o.sz / 2])}" euler="0 0 {o.yaw:.6g}" rgba="0.55 0.35 0.25 1" {receive_all}/>'
        for i, o in enumerate(scene.obstacles))
    return f"""<mujoco model="ers_scene">
  <compiler angle="radian" autolimits="true"/>
  <worldbody>
    <geom name="table" type="plane" size="2 2 0.05" rgba="0.62 0.5 0.38 1" contype="0" conaffinity="{ROBOT_BIT}"/>
    <geom name="cup" type="cylinder" size="{CUP_RADIUS} {CUP_HEIGHT / 2}" pos="0 0 {CUP_HEIGHT / 2}" rgba="0.9 0.1 0.1 1" {receive_all}/>
    {boxes}
    {_arm_xml()}
  </worldbody>
</mujoco>"""


def build_model(scene: ErsScene):
    """The compiled MjModel; every arm geom is made a collider (links: ROBOT_BIT, pedestal: PEDESTAL_BIT)."""
    import mujoco

    spec = mujoco.MjSpec.from_string(scene_mjcf(scene))
    base = spec.body("base")
    for geom in base.geoms:  # the pedestal: collides with obstacles and the cup, not the table it stands on
        geom.contype, geom.conaffinity = PEDESTAL_BIT, 0
    for child in base.bodies:
        for geom in child.find_all(mujoco.mjtObj.mjOBJ_GEOM):
            geom.contype, geom.conaffinity = ROBOT_BIT, 0
    return spec.compile()
