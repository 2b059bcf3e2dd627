"""Brute-force Count of Distinct Grasp Trajectories (CDGT, seed 001 eq. 3.1) and the ERS (eq. 3.2).

Candidate grasps: "two grasps [are] distinct if the approach angle differs by at least pi/4", which
gives 17 approaches for a cup (Fig. 3.1): 8 horizontal, 8 from 45 deg above, 1 from the top; none
from below the table. Each ring starts on the line from the base to the cup (``approach_frame``
"bearing"), so the approaches are the same relative to the base wherever it stands. A grasp from
base position p counts when (a) mink finds an IK solution for the grasp pose (the TCP at the
cup's centre at GRASP_HEIGHT, its approach axis along the candidate, the roll about that axis free
since the cup is round) and for the pre-grasp PREGRASP_BACKOFF behind it, both collision-free, with a collision-free straight approach between them, and (b)
OMPL's RRT-Connect finds a collision-free joint path from home (upright, see :func:`home`) to the
pre-grasp, with MuJoCo's collision detection as the validity checker.

Work is shared because the base only translates: the IK solutions and the obstacle-free (empty
scene) paths of each (grid point, approach) are the same in every scene, so they are computed
once (:class:`GraspTable`), for one position per distance from the cup, turned to every bearing
(:func:`positions_to_solve`). A scene then only re-checks them against its obstacles, and plans
only where the stored path collides. Grid points out of the arm's reach of every obstacle keep
their empty-scene CDGT. Only grasps feasible in the empty scene are tried with obstacles, so
CDGT(p, O) <= CDGT(p, {}) holds by construction (eq. 3.1's remark), and a path valid among more
obstacles is valid among fewer.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import asdict, dataclass

import numpy as np

from lerobot_lang.ers.scene import (
    GRID_HALF,
    GRID_N,
    ErsScene,
    build_model,
    grid_points,
    point_to_polygon_distance,
)

GRASP_HEIGHT = 0.06  # m, TCP height at the grasp (as the project's expert)
PREGRASP_BACKOFF = 0.10  # m behind the grasp along the approach axis
HOME = np.zeros(6)  # the arm upright over its base: collision-free wherever the pedestal is
# Planning bounds: the pan turns +-2 pi (the model's range), the other joints +-pi (IK solutions are
# wrapped into them). A goal pan q and q -+ 2 pi are the same pose, reached by turning either way:
# with the base 20 cm from the cup, the upper arm cannot swing past the cup, so both must be tried.
JOINT_LOW = np.array([-2 * np.pi, -np.pi, -np.pi, -np.pi, -np.pi, -np.pi])
JOINT_HIGH = -JOINT_LOW
SAFETY_MARGIN = 0.005  # m, contacts closer than this count as collisions
MOTION_STEP = 0.03  # rad, joint-space step when checking a straight motion
PLAN_ATTEMPTS = 3  # RRT-Connect solves for a path that ArmChecker.path_free accepts too (Planner.plan)
IK_POS_TOL, IK_AXIS_TOL = 2e-3, 2e-2  # m, rad
APPROACH_FRAMES = ("bearing", "world")
MAX_SOLUTIONS = 3  # IK solutions kept per (grid point, approach): obstacles may block one branch only
RANDOM_SEEDS = 4  # random IK seeds tried when the structured ones found no collision-free grasp


@dataclass(frozen=True)
class ErsConfig:
    """What defines a CDGT computation; its hash names the cached empty-scene table."""

    grid_n: int = GRID_N  # grid points per side
    grid_half: float = GRID_HALF  # m, the grid covers [-grid_half, grid_half]^2 around the cup
    n_azimuth: int = 8  # approaches per elevation ring: 8 = the seed's pi/4 spacing (17 approaches)
    plan_time: float = 0.5  # s, RRT-Connect time limit per problem in the empty scene (computed once)
    ik_iters: int = 150  # mink iterations per IK attempt
    scene_plan_time: float = 0.1  # s, RRT-Connect time limit per problem in a scene with obstacles
    approach_frame: str = "bearing"  # azimuth 0 of the approaches: "bearing" (the line from the base) or "world" (+x)

    def __post_init__(self):
        if self.approach_frame not in APPROACH_FRAMES:
            raise ValueError(f"approach_frame must be one of {APPROACH_FRAMES}, got {self.approach_frame!r}")

    @staticmethod
    def from_dict(fields: dict) -> ErsConfig:
        """A stored config; one written before ``approach_frame`` existed used world-fixed approaches."""
        return ErsConfig(**{"approach_frame": "world", **fields})

    def key(self) -> str:
        """Hash of what the empty-scene table depends on (not scene_plan_time)."""
        fields = {k: v for k, v in asdict(self).items() if k != "scene_plan_time"}
        if self.approach_frame == "bearing":
            fields["table"] = "one solve per distance, paths from the turned home"  # see compute_grasp_table
        return hashlib.sha1(json.dumps(fields, sort_keys=True).encode()).hexdigest()[:12]


def approach_directions(n_azimuth: int = 8, bearing: float = 0.0) -> np.ndarray:
    """Unit approach axes (A, 3), pointing from the gripper into the cup: 2 rings of n_azimuth and the top.

    ``bearing`` (rad) is the azimuth of the first approach of each ring: the gripper then comes from
    the cup's side facing that direction.
    """
    out = []
    for elevation in (0.0, np.pi / 4):
        for k in range(n_azimuth):
            a = bearing + 2 * np.pi * k / n_azimuth
            out.append(-np.array([np.cos(elevation) * np.cos(a), np.cos(elevation) * np.sin(a), np.sin(elevation)]))
    out.append(np.array([0.0, 0.0, -1.0]))
    return np.array(out)


def point_approaches(config: ErsConfig, xy: np.ndarray) -> np.ndarray:
    """The approaches (A, 3) tried from base position ``xy``.

    "bearing": the rings start at the base's own bearing seen from the cup, so every base position
    sees the same approaches relative to the line from it to the cup, and the empty-scene CDGT is a
    function of the distance alone (Fig. 3.3's ring), as the seed's rotation-invariant features assume.
    "world": the rings start at +x wherever the base stands (how labels were made before 2026-12-23):
    a base at bearing 22.5 deg sees the approaches 22.5 deg off its line, one at 0 deg on it, so the
    empty map varies with the bearing (RESULTS.md, ERS).
    """
    bearing = float(np.arctan2(xy[1], xy[0])) if config.approach_frame == "bearing" else 0.0
    return approach_directions(config.n_azimuth, bearing)


def tool_frame(approach: np.ndarray) -> np.ndarray:
    """A rotation whose z axis is ``approach`` (its roll is left free by the IK)."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(approach[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(helper, approach)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(approach, x), approach], axis=1)


def wrap(q: np.ndarray) -> np.ndarray:
    return (np.asarray(q) + np.pi) % (2 * np.pi) - np.pi


class ArmChecker:
    """MuJoCo collision checks of the arm (6 joints, fingers open) with its base at a grid point."""

    def __init__(self, scene: ErsScene):
        import mujoco

        self.mujoco = mujoco
        self.model = build_model(scene)
        self.model.geom_margin[:] = SAFETY_MARGIN
        self.data = mujoco.MjData(self.model)
        self.base = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "base")
        self.cup = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "cup")
        self.cup_affinity = int(self.model.geom_conaffinity[self.cup])
        self.checks = 0

    def set_base(self, xy: np.ndarray) -> None:
        self.model.body_pos[self.base, :2] = xy

    def set_cup_collisions(self, on: bool) -> None:
        """The cup is an obstacle on the way to the pre-grasp, not between the fingers at the grasp."""
        self.model.geom_conaffinity[self.cup] = self.cup_affinity if on else 0

    def free(self, q: np.ndarray) -> bool:
        self.checks += 1
        self.data.qpos[:6] = q
        self.mujoco.mj_kinematics(self.model, self.data)
        self.mujoco.mj_collision(self.model, self.data)
        return self.data.ncon == 0

    def motion_free(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        n = max(1, int(np.ceil(np.max(np.abs(q1 - q0)) / MOTION_STEP)))
        return all(self.free(q0 + (q1 - q0) * t) for t in np.linspace(0.0, 1.0, n + 1)[1:])

    def path_free(self, path: np.ndarray) -> bool:
        return all(self.motion_free(a, b) for a, b in zip(path[:-1], path[1:], strict=True))

    def grasp_free(self, q_grasp: np.ndarray, q_pre: np.ndarray) -> bool:
        """Pre-grasp free of everything; grasp and the straight approach free of all but the cup."""
        self.set_cup_collisions(True)
        ok = self.free(q_pre)
        self.set_cup_collisions(False)
        ok = ok and self.free(q_grasp) and self.motion_free(q_pre, q_grasp)
        self.set_cup_collisions(True)
        return ok


def reach_radius(checker: ArmChecker, samples: int = 3000, seed: int = 0) -> float:
    """Horizontal reach (m) of any arm geom from the base axis, over random configurations (+5 cm)."""
    m, d = checker.model, checker.data
    rng = np.random.default_rng(seed)
    checker.set_base(np.zeros(2))
    arm_geoms = np.flatnonzero(m.geom_contype > 0)
    best = 0.0
    configs = np.vstack([rng.uniform(-np.pi, np.pi, size=(samples, 6)), [[0, np.pi / 2, 0, 0, 0, 0]]])
    for q in configs:
        d.qpos[:6] = q
        checker.mujoco.mj_kinematics(m, d)
        best = max(best, float(np.max(np.hypot(*d.geom_xpos[arm_geoms, :2].T) + m.geom_rbound[arm_geoms])))
    return best + 0.05


class Planner:
    """OMPL RRT-Connect in the 6-d joint box, MuJoCo collision checks as its validity checker."""

    def __init__(self, checker: ArmChecker, plan_time: float):
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou

        ou.setLogLevel(ou.LOG_NONE)
        self.ob, self.og, self.plan_time, self.checker = ob, og, plan_time, checker
        self.space = ob.RealVectorStateSpace(6)
        bounds = ob.RealVectorBounds(6)
        for i in range(6):
            bounds.setLow(i, float(JOINT_LOW[i]))
            bounds.setHigh(i, float(JOINT_HIGH[i]))
        self.space.setBounds(bounds)
        self.setup = og.SimpleSetup(self.space)
        self.setup.setStateValidityChecker(lambda s: checker.free(np.array([s[i] for i in range(6)])))
        # Checking resolution as a fraction of the space's extent (about 17 rad): about 0.03 rad.
        self.setup.getSpaceInformation().setStateValidityCheckingResolution(0.002)
        self.setup.setPlanner(og.RRTConnect(self.setup.getSpaceInformation()))

    def _state(self, q: np.ndarray):
        state = self.space.allocState()
        for i in range(6):
            state[i] = float(q[i])
        return state

    def plan(self, q_start: np.ndarray, q_goal: np.ndarray, attempts: int = PLAN_ATTEMPTS) -> np.ndarray | None:
        """A collision-free joint path (k, 6) from q_start to q_goal (or a pan equivalent), None within plan_time.

        OMPL checks each edge at its own resolution (Euclidean in joint space), :meth:`ArmChecker.path_free`
        at MOTION_STEP per joint: their samples differ, so an edge grazing an obstacle can pass one and
        fail the other. A path is returned only when ``path_free`` accepts it too (a new solve otherwise,
        up to ``attempts``), so that every stored path is one the scene check reuses.
        """
        for _ in range(attempts):
            self.setup.clear()
            self.setup.setStartState(self._state(q_start))
            goal = self.ob.GoalStates(self.setup.getSpaceInformation())
            for q in pan_equivalents(q_goal):
                goal.addState(self._state(q))
            self.setup.setGoal(goal)
            self.setup.solve(self.plan_time)
            if not self.setup.haveExactSolutionPath():
                return None
            path = self.setup.getSolutionPath()
            path = np.array([[path.getState(k)[i] for i in range(6)] for k in range(path.getStateCount())])
            if self.checker.path_free(path):
                return path
        return None


def pan_equivalents(q: np.ndarray) -> list[np.ndarray]:
    """q and its copies with the pan turned by -+2 pi, within the planning bounds."""
    out = []
    for turn in (0.0, -2 * np.pi, 2 * np.pi):
        v = np.array(q, dtype=np.float64)
        v[0] += turn
        if JOINT_LOW[0] <= v[0] <= JOINT_HIGH[0]:
            out.append(v)
    return out


def home(config: ErsConfig, xy: np.ndarray) -> np.ndarray:
    """Where every path from base position ``xy`` starts: the arm upright over its base (HOME), its
    pan turned by the base's bearing seen from the cup when the approaches follow that bearing, so
    that a turned base's problem is the same problem turned (:func:`positions_to_solve`)."""
    start = HOME.copy()
    if config.approach_frame == "bearing":
        start[0] = float(np.arctan2(xy[1], xy[0]))
    return start


def find_path(checker: ArmChecker, planner: Planner, q_goal: np.ndarray, start: np.ndarray = HOME) -> np.ndarray | None:
    """Straight from ``start`` if that is free (for q_goal or a pan equivalent), else RRT-Connect."""
    for q in pan_equivalents(q_goal):
        if checker.motion_free(start, q):
            return np.stack([start, q])
    return planner.plan(start, q_goal)


class GraspIK:
    """mink IK for a TCP position and approach axis (roll about the axis free), from a few seeds."""

    def __init__(self, model, iters: int):
        import mink

        from lerobot_lang.envs.expert import HOME_SEED, TOP_DOWN_AZIMUTH, TOP_DOWN_SEED

        self.mink, self.iters = mink, iters
        self.configuration = mink.Configuration(model)
        # The error is a body twist (local frame): a zero cost on its z rotation frees the roll.
        self.frame = mink.FrameTask("tcp", "site", position_cost=1.0, orientation_cost=[1.0, 1.0, 0.0], lm_damping=1e-3)
        self.limits = [mink.ConfigurationLimit(model)]
        self.seeds = [(HOME_SEED, float(np.arctan2(-0.3, -0.3))), (TOP_DOWN_SEED, TOP_DOWN_AZIMUTH)]
        self.model = model

    def solve(self, pos: np.ndarray, approach: np.ndarray, seed_q: np.ndarray) -> np.ndarray | None:
        q = np.zeros(self.model.nq)
        q[:6] = seed_q
        self.configuration.update(q)
        self.frame.set_target(self.mink.SE3.from_rotation_and_translation(self.mink.SO3.from_matrix(tool_frame(approach)), pos))
        best, best_at = np.inf, 0
        for k in range(self.iters):
            vel = self.mink.solve_ik(self.configuration, [self.frame], 0.5, "daqp", 1e-3, limits=self.limits)
            self.configuration.integrate_inplace(vel, 0.5)
            pos_err, axis_err = self._errors(pos, approach)
            if pos_err < IK_POS_TOL and axis_err < IK_AXIS_TOL:
                return wrap(self.configuration.q[:6])
            if pos_err + 0.1 * axis_err < 0.98 * best:
                best, best_at = pos_err + 0.1 * axis_err, k
            elif k - best_at > 15:  # stalled (out of reach or stuck at a joint limit)
                return None
        return None

    def _errors(self, pos: np.ndarray, approach: np.ndarray) -> tuple[float, float]:
        tcp = self.configuration.get_transform_frame_to_world("tcp", "site")
        axis = tcp.rotation().as_matrix()[:, 2]
        return float(np.linalg.norm(tcp.translation() - pos)), float(np.arccos(np.clip(axis @ approach, -1, 1)))

    def seeds_towards(self, base_xy: np.ndarray) -> list[np.ndarray]:
        """The seed configurations with the pan turned from their TCP azimuth to the cup's."""
        azimuth = float(np.arctan2(-base_xy[1], -base_xy[0]))
        return [np.concatenate([[wrap(q[0] + azimuth - a)], q[1:]]) for q, a in self.seeds]


@dataclass
class GraspTable:
    """The empty-scene results per (grid point, approach, IK solution), shared by every scene.

    ``q_grasp`` / ``q_pre`` are (P, A, S, 6), NaN where that IK seed gave nothing usable;
    ``approaches`` (P, A, 3) are each point's (:func:`point_approaches`);
    ``path_solution`` (P, A) is the solution index whose HOME path was found (-1: none), and that
    path is ``paths[path_start[p, a]: path_start[p, a] + path_len[p, a]]``.
    """

    config: ErsConfig
    points: np.ndarray
    approaches: np.ndarray
    q_grasp: np.ndarray
    q_pre: np.ndarray
    path_solution: np.ndarray
    path_start: np.ndarray
    path_len: np.ndarray
    paths: np.ndarray
    reach: float
    seconds: float

    @property
    def feasible(self) -> np.ndarray:
        return self.path_solution >= 0

    @property
    def cdgt(self) -> np.ndarray:
        return self.feasible.sum(axis=1)

    @property
    def max_cdgt(self) -> int:
        return int(self.cdgt.max())

    def path(self, p: int, a: int) -> np.ndarray:
        return self.paths[self.path_start[p, a]: self.path_start[p, a] + self.path_len[p, a]]

    def save(self, path) -> None:
        from lerobot_lang.ers.io import atomic_savez

        atomic_savez(path, config=json.dumps(asdict(self.config)), points=self.points, approaches=self.approaches,
                     q_grasp=self.q_grasp, q_pre=self.q_pre, path_solution=self.path_solution,
                     path_start=self.path_start, path_len=self.path_len, paths=self.paths,
                     reach=self.reach, seconds=self.seconds)

    @staticmethod
    def load(path) -> GraspTable:
        with np.load(path, allow_pickle=False) as f:
            points = f["points"]
            approaches = f["approaches"]  # (A, 3) in tables written before per-point approaches
            if approaches.ndim == 2:
                approaches = np.broadcast_to(approaches, (len(points), *approaches.shape)).copy()
            return GraspTable(config=ErsConfig.from_dict(json.loads(str(f["config"]))), points=points,
                              approaches=approaches, q_grasp=f["q_grasp"], q_pre=f["q_pre"],
                              path_solution=f["path_solution"], path_start=f["path_start"],
                              path_len=f["path_len"], paths=f["paths"], reach=float(f["reach"]),
                              seconds=float(f["seconds"]))


def empty_scene_rows(config: ErsConfig, solves: list[tuple[int, np.ndarray]]) -> list[tuple]:
    """IK solutions and HOME paths in the empty scene for some (index, base position) pairs (one
    worker's share): rows (index, q_grasp, q_pre, path_solution, paths)."""
    checker = ArmChecker(ErsScene(seed=0, obstacles=()))
    ik = GraspIK(checker.model, config.ik_iters)
    planner = Planner(checker, config.plan_time)
    reach = reach_radius(checker)
    return [(i, *_empty_point(checker, ik, planner, xy, point_approaches(config, xy), reach, home(config, xy)))
            for i, xy in solves]


def positions_to_solve(config: ErsConfig, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(base positions to solve (S, 2), each grid point's solved position (P,), its pan turn (P,) rad).

    With approaches relative to the bearing the empty scene is the same problem turned about the cup
    at every bearing: the base only translates and the pan axis is vertical, so turning the scene by
    beta about the cup is turning the arm's pan by beta. One position per distance, (d, 0), is solved,
    and each grid point at that distance takes its solutions turned by its bearing; the empty-scene
    CDGT is then exactly a function of the distance (Fig. 3.3's ring), not of which IK seed or
    RRT-Connect run happened to succeed at that point (RESULTS.md, ERS). World-fixed approaches
    solve every grid point.
    """
    if config.approach_frame == "world":
        return points, np.arange(len(points)), np.zeros(len(points))
    distance = np.round(np.linalg.norm(points, axis=1), 9)
    unique, solved = np.unique(distance, return_inverse=True)
    return np.stack([unique, np.zeros_like(unique)], axis=1), solved, np.arctan2(points[:, 1], points[:, 0])


def turned_row(row: tuple, turn: float) -> tuple:
    """(q_grasp, q_pre, path_solution, paths) of a base turned by ``turn`` about the cup, from its
    solved position's row (index, q_grasp, q_pre, path_solution, paths): every joint
    solution's pan turned (grasps wrapped as the IK wraps them), and each path with it, from the
    turned base's own :func:`home`."""
    _, q_grasp, q_pre, solution, paths = row
    pan = np.zeros(6)
    pan[0] = turn
    turned_paths = [None if path is None else path + pan for path in paths]
    return wrap(q_grasp + pan), wrap(q_pre + pan), solution, turned_paths


def _empty_point(checker, ik, planner, xy, approaches, reach, start):
    q_grasp = np.full((len(approaches), MAX_SOLUTIONS, 6), np.nan)
    q_pre = np.full_like(q_grasp, np.nan)
    solution = np.full(len(approaches), -1)
    paths: list[np.ndarray | None] = [None] * len(approaches)
    checker.set_base(xy)  # the IK shares the checker's model
    if np.hypot(*xy) > reach or not checker.free(start):
        return q_grasp, q_pre, solution, paths
    rng = np.random.default_rng(int(1e6 * abs(xy[0]) + 1e3 * abs(xy[1])))
    for a, approach in enumerate(approaches):
        solutions = _grasp_solutions(checker, ik, xy, approach, rng)
        for s, (qg, qp) in enumerate(solutions):
            q_grasp[a, s], q_pre[a, s] = qg, qp
            if solution[a] < 0:
                path = find_path(checker, planner, qp, start)
                if path is not None:
                    solution[a], paths[a] = s, path
    return q_grasp, q_pre, solution, paths


def _grasp_solutions(checker, ik, xy, approach, rng) -> list[tuple[np.ndarray, np.ndarray]]:
    """Up to MAX_SOLUTIONS distinct collision-free (grasp, pre-grasp) IK pairs for one approach.

    The seeds turned towards the cup come first; RANDOM_SEEDS random ones are tried only when they
    found nothing (the free roll lets a different wrist branch clear the table).
    """
    grasp_pos = np.array([0.0, 0.0, GRASP_HEIGHT])
    pre_pos = grasp_pos - PREGRASP_BACKOFF * approach
    found: list[tuple[np.ndarray, np.ndarray]] = []
    seeds = ik.seeds_towards(xy)
    for k in range(len(seeds) + RANDOM_SEEDS):
        if k == len(seeds) and found:
            break
        seed_q = seeds[k] if k < len(seeds) else rng.uniform(-np.pi, np.pi, 6)
        qg = ik.solve(grasp_pos, approach, seed_q)
        qp = None if qg is None else ik.solve(pre_pos, approach, qg)
        if qp is None or any(np.max(np.abs(wrap(qg - f[0]))) < 0.3 for f in found) or not checker.grasp_free(qg, qp):
            continue
        found.append((qg, qp))
        if len(found) == MAX_SOLUTIONS:
            break
    return found


def compute_grasp_table(config: ErsConfig, workers: int = 1, progress=None) -> GraspTable:
    """The empty-scene table for ``config``, split over ``workers`` processes (``progress`` counts
    grid points; see :func:`positions_to_solve` for what is solved)."""
    start = time.perf_counter()
    points = grid_points(config.grid_n, config.grid_half)
    positions, solved, turns = positions_to_solve(config, points)
    per_position = np.bincount(solved, minlength=len(positions))
    jobs = list(enumerate(positions))
    chunks = [c for c in (jobs[i::max(1, workers * 4)] for i in range(max(1, workers * 4))) if c]
    rows = {}
    if workers <= 1:
        parts = (empty_scene_rows(config, chunk) for chunk in chunks)
    else:
        import multiprocessing as mp

        pool = mp.get_context("fork").Pool(workers)
        parts = pool.imap_unordered(_empty_rows_job, [(config, c) for c in chunks])
    try:
        for part in parts:
            rows.update((row[0], row) for row in part)
            if progress:
                progress(int(sum(per_position[row[0]] for row in part)))
    finally:
        if workers > 1:
            pool.close()
            pool.join()
    grid_rows = [(p, *turned_row(rows[solved[p]], float(turns[p]))) for p in range(len(points))]
    return _assemble(config, points, grid_rows, time.perf_counter() - start)


def _empty_rows_job(args):
    return empty_scene_rows(*args)


def _assemble(config, points, rows, seconds) -> GraspTable:
    approaches = np.stack([point_approaches(config, xy) for xy in points])
    rows = sorted(rows, key=lambda r: r[0])
    path_start = np.zeros((len(points), len(approaches)), dtype=np.int64)
    path_len = np.zeros_like(path_start)
    chunks, offset = [], 0
    for p, _, _, _, paths in rows:
        for a, path in enumerate(paths):
            if path is not None:
                path_start[p, a], path_len[p, a] = offset, len(path)
                chunks.append(path)
                offset += len(path)
    checker = ArmChecker(ErsScene(seed=0, obstacles=()))
    return GraspTable(config=config, points=points, approaches=approaches,
                      q_grasp=np.stack([r[1] for r in rows]), q_pre=np.stack([r[2] for r in rows]),
                      path_solution=np.stack([r[3] for r in rows]), path_start=path_start, path_len=path_len,
                      paths=np.concatenate(chunks) if chunks else np.zeros((0, 6)),
                      reach=reach_radius(checker), seconds=seconds)


@dataclass
class SceneResult:
    """Brute-force result of one scene: the feasible grasps (P, A), CDGT, ERS and the time spent."""

    feasible: np.ndarray
    cdgt: np.ndarray
    ers: np.ndarray
    seconds: float
    planned: int


def scene_cdgt(scene: ErsScene, table: GraspTable) -> SceneResult:
    """CDGT(p, c, O) at every grid point, re-using the empty-scene table (see the module docstring)."""
    start = time.perf_counter()
    checker = ArmChecker(scene)
    planner = Planner(checker, table.config.scene_plan_time)
    feasible = np.zeros_like(table.feasible)
    planned = 0
    corners = [o.corners() for o in scene.obstacles]
    for p in np.flatnonzero(table.cdgt > 0):
        xy = table.points[p]
        near = min((point_to_polygon_distance(xy[None], c)[0] for c in corners), default=np.inf)
        if near > table.reach:  # no link can touch any obstacle: the empty-scene result stands
            feasible[p] = table.feasible[p]
            continue
        checker.set_base(xy)
        upright = home(table.config, xy)
        if not checker.free(upright):
            continue
        for a in np.flatnonzero(table.feasible[p]):
            feasible[p, a], did_plan = _grasp_feasible(checker, planner, table, p, a, upright)
            planned += did_plan
    cdgt = feasible.sum(axis=1)
    return SceneResult(feasible=feasible, cdgt=cdgt, ers=ers_from_cdgt(cdgt, table.max_cdgt),
                       seconds=time.perf_counter() - start, planned=planned)


def _grasp_feasible(checker, planner, table, p, a, start) -> tuple[bool, bool]:
    """Whether grasp a from point p survives the scene's obstacles; second value: whether RRT-Connect ran."""
    planned = False
    for s in range(table.q_grasp.shape[2]):
        qg, qp = table.q_grasp[p, a, s], table.q_pre[p, a, s]
        if np.isnan(qg[0]) or not checker.grasp_free(qg, qp):
            continue
        if s == table.path_solution[p, a] and checker.path_free(table.path(p, a)):
            return True, planned
        planned = True
        if find_path(checker, planner, qp, start) is not None:
            return True, planned
    return False, planned


def ers_from_cdgt(cdgt: np.ndarray, max_empty_cdgt: int) -> np.ndarray:
    """Eq. 3.2: ERS(p, c, O) = CDGT(p, c, O) / max_p CDGT(p, c, {})."""
    return np.asarray(cdgt, dtype=np.float64) / max(1, max_empty_cdgt)


__all__ = ["ErsConfig", "GraspTable", "SceneResult", "approach_directions", "compute_grasp_table", "point_approaches",
           "ers_from_cdgt", "scene_cdgt"]
