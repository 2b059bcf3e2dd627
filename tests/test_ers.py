"""Ease-of-reach score: brute-force CDGT/ERS, features, estimator, metrics and the ``ers`` CLI.

The brute force runs on a 3 x 3 grid with 9 approaches and 0.05 s of planning, computed once.
"""

from __future__ import annotations

import fractions

import numpy as np
import pytest

from lerobot_lang.ers.cdgt import (
    ErsConfig,
    GraspTable,
    approach_directions,
    compute_grasp_table,
    ers_from_cdgt,
    point_approaches,
    scene_cdgt,
)
from lerobot_lang.ers.evaluate import (
    average_relevant_error,
    chosen_position,
    error_types,
    relevant_points,
    table_by_obstacle_count,
)
from lerobot_lang.ers.features import (
    CLEARANCE_CAP,
    FEATURES,
    SCENE_MAP,
    feature_matrix,
    nearest_obstacle_points,
    scene_features,
    scene_map_features,
)
from lerobot_lang.ers.scene import (
    ErsScene,
    Obstacle,
    grid_points,
    point_to_polygon_distance,
    sample_scene,
)

TINY = ErsConfig(grid_n=3, grid_half=0.5, n_azimuth=4, plan_time=0.05, scene_plan_time=0.05)


@pytest.fixture(scope="module")
def table():
    return compute_grasp_table(TINY, workers=1)


def test_sampled_obstacles_follow_the_seed_ranges():
    scene = sample_scene(7, n_obstacles=9)
    assert scene == sample_scene(7, n_obstacles=9)  # seeded
    for o in scene.obstacles:
        assert all(0.10 <= s <= 0.35 for s in (o.sx, o.sy, o.sz))
        assert 0.10 <= point_to_polygon_distance(np.zeros((1, 2)), o.corners())[0] <= 1.0
    assert 1 <= len(sample_scene(3).obstacles) <= 9


def test_empty_scene_ers_is_at_most_one_and_zero_on_the_cup(table):
    ers = ers_from_cdgt(table.cdgt, table.max_cdgt)
    assert ers.max() == 1.0 and ers.min() >= 0.0
    centre = int(np.argmin(np.linalg.norm(table.points, axis=1)))
    assert ers[centre] == 0.0  # the base's pedestal would stand in the cup
    assert table.feasible.shape == (9, 9) and table.cdgt.sum() > 0


def test_every_base_position_sees_the_same_approaches_relative_to_its_line_to_the_cup(table):
    """approach_frame="bearing": turning a base position about the cup turns its approaches with it."""
    for xy in ([0.5, 0.0], [0.0, -0.4], [-0.3, 0.3], [0.2, 0.7]):
        bearing = np.arctan2(xy[1], xy[0])
        c, s = np.cos(bearing), np.sin(bearing)
        turn = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        relative = point_approaches(TINY, np.array(xy)) @ turn  # rows turned back by -bearing
        np.testing.assert_allclose(relative, approach_directions(TINY.n_azimuth), atol=1e-12)
        # the first horizontal approach comes from the base's side of the cup, towards the cup
        np.testing.assert_allclose(point_approaches(TINY, np.array(xy))[0, :2], -np.array([c, s]), atol=1e-12)
    world = ErsConfig(**{**TINY.__dict__, "approach_frame": "world"})
    np.testing.assert_allclose(point_approaches(world, np.array([0.0, -0.4])), approach_directions(4))
    assert table.approaches.shape == (9, 9, 3)
    with pytest.raises(ValueError, match="approach_frame"):
        ErsConfig(approach_frame="base")


def test_the_bearing_frame_table_is_a_ring_and_its_turned_grasps_hold_the_cup(table):
    """One solve per distance, turned to each bearing: the empty-scene CDGT depends on the distance
    alone, and every turned grasp still puts the TCP on the cup along that point's own approach."""
    import mujoco

    from lerobot_lang.ers.cdgt import GRASP_HEIGHT, ArmChecker, home

    distance = np.round(np.linalg.norm(table.points, axis=1), 9)
    for d in np.unique(distance):
        assert len(set(table.cdgt[distance == d].tolist())) == 1
    assert table.cdgt.max() > 0
    checker = ArmChecker(ErsScene(seed=0, obstacles=()))
    tcp = mujoco.mj_name2id(checker.model, mujoco.mjtObj.mjOBJ_SITE, "tcp")
    checked = 0
    for p in np.flatnonzero(table.cdgt > 0):
        checker.set_base(table.points[p])
        for a in np.flatnonzero(table.feasible[p]):
            s = table.path_solution[p, a]
            q = table.q_grasp[p, a, s]
            checker.data.qpos[:6] = q
            mujoco.mj_kinematics(checker.model, checker.data)
            np.testing.assert_allclose(checker.data.site_xpos[tcp], [0, 0, GRASP_HEIGHT], atol=5e-3)
            axis = checker.data.site_xmat[tcp].reshape(3, 3)[:, 2]
            assert axis @ table.approaches[p, a] > np.cos(0.05)
            assert checker.path_free(table.path(p, a)) and checker.grasp_free(q, table.q_pre[p, a, s])
            np.testing.assert_allclose(table.path(p, a)[0], home(TINY, table.points[p]))  # its own home
            checked += 1
    assert checked > 0


def test_the_planner_returns_only_paths_its_own_check_accepts(monkeypatch):
    """OMPL's edge checks sample differently from ArmChecker.path_free; a path the second refuses is
    solved again, and none is returned when every attempt is refused."""
    from lerobot_lang.ers.cdgt import HOME, ArmChecker, Planner

    checker = ArmChecker(ErsScene(seed=0, obstacles=()))
    checker.set_base(np.array([-0.6, 0.0]))
    planner = Planner(checker, plan_time=0.2)
    goal = HOME + np.array([1.0, 0.3, 0.2, 0.0, 0.0, 0.0])  # free, as is the straight motion to it
    verdicts = iter([False, True])
    seen = []
    monkeypatch.setattr(checker, "path_free", lambda path: seen.append(path) or next(verdicts))
    path = planner.plan(HOME, goal)
    assert path is not None and len(seen) == 2 and path is seen[1]
    monkeypatch.setattr(checker, "path_free", lambda path: False)
    assert planner.plan(HOME, goal, attempts=2) is None


def test_a_table_stored_before_the_approach_frame_loads_as_world_fixed(table, tmp_path):
    import json
    from dataclasses import asdict

    old = {k: v for k, v in asdict(table.config).items() if k != "approach_frame"}
    arrays = {name: getattr(table, name) for name in ("points", "q_grasp", "q_pre", "path_solution",
                                                      "path_start", "path_len", "paths")}
    np.savez(tmp_path / "old.npz", config=json.dumps(old), approaches=approach_directions(4), reach=table.reach,
             seconds=table.seconds, **arrays)
    loaded = GraspTable.load(tmp_path / "old.npz")
    assert loaded.config.approach_frame == "world" and loaded.approaches.shape == (9, 9, 3)
    assert loaded.config.key() != TINY.key()  # never mistaken for a bearing-frame table in the cache


def test_ers_is_zero_out_of_reach():
    far = compute_grasp_table(ErsConfig(grid_n=2, grid_half=1.4, n_azimuth=4, plan_time=0.05))
    assert np.linalg.norm(far.points, axis=1).min() > far.reach
    assert far.cdgt.sum() == 0


def test_adding_obstacles_never_raises_cdgt(table):
    """Eq. 3.1's remark / eq. 3.3: CDGT(p, O + o) <= CDGT(p, O) <= CDGT(p, {})."""
    for seed in (1, 2):
        scene = sample_scene(seed, n_obstacles=2)
        extra = sample_scene(seed + 100, n_obstacles=2).obstacles
        few = scene_cdgt(scene, table)
        more = scene_cdgt(scene.with_obstacles(scene.obstacles + extra), table)
        assert np.all(few.cdgt <= table.cdgt)
        assert np.all(more.cdgt <= few.cdgt)
        assert np.all((more.ers >= 0) & (more.ers <= 1))


def test_an_obstacle_over_the_base_blocks_every_grasp_from_there(table):
    p = int(np.argmax(table.cdgt))
    x, y = table.points[p]
    blocked = scene_cdgt(ErsScene(seed=0, obstacles=(Obstacle(x, y, 0.3, 0.3, 0.3, 0.0),)), table)
    assert blocked.cdgt[p] == 0 and table.cdgt[p] > 0
    assert blocked.cdgt.sum() < table.cdgt.sum()


def test_features_of_a_hand_built_scene():
    scene = ErsScene(seed=0, obstacles=(Obstacle(0.5, 0.0, 0.2, 0.2, 0.2, 0.0),))
    f = dict(zip(FEATURES, scene_features(scene, np.array([[1.0, 0.0], [0.0, 1.0]])).T, strict=True))
    np.testing.assert_allclose(f["L1"], [0.4, np.hypot(0.4, 0.9)], atol=1e-9)
    np.testing.assert_allclose(f["L2"], [1.0, 1.0], atol=1e-9)
    np.testing.assert_allclose(f["theta"], [0.0, np.arctan2(0.4, 0.9)], atol=1e-9)
    np.testing.assert_allclose(f["L3"], [0.0, 0.8], atol=1e-9)  # blocked; free up to x = 0.4 on both sides
    np.testing.assert_allclose(f["FF"], [0.008 / 0.25, 0.008 / 1.25], atol=1e-12)  # eq. 3.5


def test_the_scene_map_sees_which_side_of_the_cup_and_of_the_base_is_blocked():
    """The scene map (ours): a 20 cm tall box east of the cup blocks the clearance on the cup's east
    side, which is the side facing a base to the east (azimuth 0) and the far side for a base to the
    west (azimuth 4); the polar band 10-25 cm shows its height there only; a base 40 cm east of the cup
    has it 20 cm ahead (towards the cup), not 10 cm ahead, none behind."""
    box = Obstacle(0.19, 0.0, 0.08, 0.1, 0.2, 0.0)  # x 0.15-0.23, |y| < 0.05
    points = np.array([[0.8, 0.0], [-0.8, 0.0], [0.39, 0.0]])
    f = [dict(zip(SCENE_MAP, row, strict=True)) for row in scene_map_features(ErsScene(0, (box,)), points)]
    east, west, near = f
    assert east["clearance_0"] == 0.0 and east["clearance_4"] == CLEARANCE_CAP
    assert west["clearance_0"] == CLEARANCE_CAP and west["clearance_4"] == 0.0
    assert east["polar_0_0"] == pytest.approx(0.2) and east["polar_8_0"] == 0.0
    assert west["polar_8_0"] == pytest.approx(0.2) and west["polar_0_0"] == 0.0
    assert east["polar_0_1"] == 0.0  # nothing 25-45 cm out
    assert near["base_0_1"] == pytest.approx(0.2) and near["base_4_1"] == 0.0 and near["base_0_0"] == 0.0  # 20 / 10 cm
    free = scene_map_features(ErsScene(0, ()), points)
    assert free.shape == (3, len(SCENE_MAP)) and (free[:, :8] == CLEARANCE_CAP).all() and (free[:, 8:] == 0).all()
    both = feature_matrix((*FEATURES, *SCENE_MAP), ErsScene(0, (box,)), points)
    np.testing.assert_array_equal(both[:, len(FEATURES):], scene_map_features(ErsScene(0, (box,)), points))


def test_the_scene_map_turns_with_the_scene():
    """Turning a scene and the base positions together leaves the map as it was (it is read in the
    frame of each base's line to the cup, as the bearing-frame labels are): the clearances exactly,
    the raster's heights up to the cells a turned footprint's edge crosses, far closer than the map of
    the turned scene from the bases left where they were."""
    scene, points = sample_scene(7, n_obstacles=6), grid_points()
    for degrees in (90.0, 37.5):  # multiples of the profiles' 2.5 deg bins
        t = np.deg2rad(degrees)
        turn = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
        turned = ErsScene(7, tuple(Obstacle(*(turn @ [o.x, o.y]), o.sx, o.sy, o.sz, o.yaw + t) for o in scene.obstacles))
        before, after = scene_map_features(scene, points), scene_map_features(turned, points @ turn.T)
        np.testing.assert_allclose(after[:, :8], before[:, :8], atol=1e-9)
        unturned_bases = scene_map_features(turned, points)
        assert np.abs(after - before).mean() < 0.15 * np.abs(unturned_bases - before).mean()


def test_the_nearest_obstacle_point_matches_a_dense_walk_round_every_footprint():
    """L1 and its closest point from the one-pass edge search, against 2,000 points along each edge."""
    rng = np.random.default_rng(3)
    obstacles = tuple(Obstacle(*rng.uniform(-0.6, 0.6, 2), *rng.uniform(0.05, 0.3, 3), rng.uniform(0, np.pi))
                      for _ in range(5))
    polygons = np.stack([o.corners() for o in obstacles])
    points = np.concatenate([rng.uniform(-1, 1, (300, 2)), polygons.mean(axis=1)])  # the centres lie inside
    closest, distance = nearest_obstacle_points(points, polygons)
    s = np.linspace(0, 1, 2000)[:, None]
    boundary = np.concatenate([a + s * (b - a) for poly in polygons for a, b in zip(poly, np.roll(poly, -1, 0), strict=True)])
    dense = np.linalg.norm(points[:, None] - boundary[None], axis=2).min(axis=1)
    inside = distance == 0
    assert inside[-5:].all() and np.array_equal(closest[inside], points[inside])
    np.testing.assert_allclose(distance[~inside], dense[~inside], atol=2e-4)
    np.testing.assert_allclose(np.linalg.norm(closest - points, axis=1), distance, atol=1e-12)


def test_widest_path_with_a_rotated_obstacle_beside_the_path():
    # A 0.2 m square turned 45 deg, centred 0.3 m off the line from (1, 0) to the cup: corner at 0.3 - 0.1 sqrt 2.
    scene = ErsScene(seed=0, obstacles=(Obstacle(0.5, 0.3, 0.2, 0.2, 0.2, np.pi / 4),))
    l3 = scene_features(scene, np.array([[1.0, 0.0]]))[0, FEATURES.index("L3")]
    assert l3 == pytest.approx(2 * (0.3 - 0.1 * np.sqrt(2)))


def test_are_and_error_types_on_a_hand_computed_grid():
    act = np.array([0.0, 0.5, 1.0, 0.0, 0.25, 0.0])
    est = np.array([0.0, 0.5, 0.75, 0.1, 0.0, 0.0])
    assert relevant_points(act, est).tolist() == [False, True, True, True, True, False]
    assert average_relevant_error(act, est) == pytest.approx((0 + 0.25 + 0.1 + 0.25) / 4)  # eqs. 3.6-3.7
    assert error_types(act, est) == {"type1": 1, "type2": 1, "type3": 1}
    assert average_relevant_error(np.zeros(4), np.zeros(4)) == 0.0
    points = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [4, 0], [5, 0]], dtype=float)
    choice = chosen_position(act, est, points)
    assert (choice.actual_at_choice, choice.actual_best, choice.distance) == (1.0, 1.0, 0.0)
    rows = [{"n_obstacles": 1, "are": 0.1, "type1": 1, "type2": 0, "type3": 2},
            {"n_obstacles": 1, "are": 0.3, "type1": 0, "type2": 1, "type3": 0},
            {"n_obstacles": 2, "are": 0.2, "type1": 0, "type2": 0, "type3": 0}]
    by_n = table_by_obstacle_count(rows)
    assert [(t["n_obstacles"], t["count"], t["type1"], t["type3"]) for t in by_n] == [(1, 2, 1, 2), (2, 1, 0, 0)]
    assert by_n[0]["are"] == pytest.approx(0.2) and by_n[0]["paper_are"] == 0.0276


def test_estimator_round_trip_through_skops(tmp_path):
    from lerobot_lang.ers.estimator import ErsEstimator, UntrustedModelError

    rng = np.random.default_rng(0)
    x = rng.uniform(0, 1.5, size=(300, 5))
    y = np.round(np.clip(1.2 - x[:, 1], 0, 1) * 15) / 15  # ERS-like: multiples of 1/15, 0 far away
    model = ErsEstimator(max_empty_cdgt=15, n_trees=20).fit(x, y)
    np.testing.assert_allclose(model.bagged_mean(x), model.model.predict(x), atol=1e-6)
    path = model.save(tmp_path / "ers.skops")
    loaded = ErsEstimator.load(path)
    np.testing.assert_array_equal(loaded.predict(x), model.predict(x))
    assert loaded.n_train == 300 and len(loaded.model.estimators_) == 20
    assert average_relevant_error(y, loaded.predict(x)) < 0.05
    assert np.all(loaded.predict(x)[x[:, 1] > 1.3] == 0)
    import skops.io as sio

    (tmp_path / "bad.skops").write_bytes(sio.dumps({"model": fractions.Fraction(1, 3), "features": list(FEATURES)}))
    with pytest.raises(UntrustedModelError, match="fractions.Fraction"):
        ErsEstimator.load(tmp_path / "bad.skops")
    (tmp_path / "junk.skops").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a skops model file"):
        ErsEstimator.load(tmp_path / "junk.skops")


def test_the_ring_estimator_reads_only_the_reachable_points_and_reports_0_elsewhere(tmp_path):
    """``fit_ring``: trees trained on the points where some scene's ERS > 0; ``estimate`` computes features at
    those alone (0 elsewhere, where no grasp exists in any scene) and survives the skops round trip."""
    from lerobot_lang.ers.estimator import ErsEstimator
    from lerobot_lang.ers.features import feature_matrix
    from lerobot_lang.ers.scene import grid_points, sample_scene

    points = grid_points(6, 0.5)
    scenes = [sample_scene(seed, n_obstacles=1 + seed % 3) for seed in range(8)]
    x = np.vstack([feature_matrix(FEATURES, scene, points) for scene in scenes])
    reach = np.linalg.norm(points, axis=1)
    ring = (reach > 0.2) & (reach < 0.45)  # the points some grasp could come from
    y = np.concatenate([np.where(ring, np.round(np.clip(1.0 - f[:, 0], 0, 1) * 15) / 15, 0.0) for f in np.split(x, 8)])
    model = ErsEstimator(max_empty_cdgt=15, n_trees=5).fit_ring(x, y, len(points))
    np.testing.assert_array_equal(model.reachable, (y.reshape(8, -1) > 0).any(axis=0))
    assert model.n_train == 8 * int(model.reachable.sum()) < len(x)
    loaded = ErsEstimator.load(model.save(tmp_path / "ring.skops"))
    np.testing.assert_array_equal(loaded.reachable, model.reachable)
    est = loaded.estimate(scenes[0], points)
    assert est.shape == (len(points),) and np.all(est[~model.reachable] == 0)
    np.testing.assert_array_equal(est[model.reachable], model.predict(feature_matrix(FEATURES, scenes[0], points[model.reachable])))
    with pytest.raises(ValueError, match="grid of"):
        loaded.estimate(scenes[0], grid_points(5, 0.5))
    with pytest.raises(ValueError, match="whole scenes"):
        ErsEstimator(max_empty_cdgt=15, n_trees=2).fit_ring(x[:-1], y[:-1], len(points))


@pytest.fixture(scope="module")
def generation(tmp_path_factory, table):
    """A 3-scene generation folder on the tiny grid, its empty-scene table pre-cached."""
    from lerobot_lang.ers.dataset import generate

    root = tmp_path_factory.mktemp("ers")
    table.save(root / "cache" / f"empty_{TINY.key()}.npz")
    todo = generate(root / "gen", 3, 5, TINY, root / "cache", workers=1, progress=False)
    assert todo == [0, 1, 2]
    return root


def test_generation_resumes_only_missing_scenes(generation):
    from lerobot_lang.ers.dataset import (
        GenerationMismatch,
        generate,
        label_path,
        load_labels,
    )

    before = {lab.index: lab.cdgt for lab in load_labels(generation / "gen")}
    label_path(generation / "gen", 1).unlink()
    assert generate(generation / "gen", 3, 5, TINY, generation / "cache", progress=False) == [1]
    after = load_labels(generation / "gen")
    assert [lab.index for lab in after] == [0, 1, 2] and [lab.n_obstacles for lab in after] == [1, 2, 3]
    np.testing.assert_array_equal(after[0].cdgt, before[0])
    with pytest.raises(GenerationMismatch):
        generate(generation / "gen", 3, 6, TINY, generation / "cache", progress=False)


def test_cli_train_evaluate_plot(generation, capsys):
    import json

    from lerobot_lang.cli import main

    gen, out = str(generation / "gen"), generation / "out"
    cache = str(generation / "cache")
    assert main(["ers", "train", "--data", gen, "--trees", "10", "--out", str(out / "m.skops")]) == 0
    assert main(["ers", "evaluate", "--data", gen, "--model", str(out / "m.skops"), "--out", str(out / "eval")]) == 0
    report = json.loads((out / "eval" / "report.json").read_text())
    assert report["summary"]["scenes"] == 3 and len(report["by_obstacles"]) == 3
    assert main(["ers", "plot", "--data", gen, "--model", str(out / "m.skops"), "--out", str(out / "plots"),
                 "--cache", cache, "--rrd"]) == 0
    for name in ("ring.png", "scene_00000.png", "scene_00001.png", "scene_00002.png"):
        assert (out / "plots" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "plots" / "ers.rrd").stat().st_size > 0
    assert main(["ers", "train", "--data", gen, "--trees", "10", "--with-empty-ers", "--cache", cache,
                 "--out", str(out / "m6.skops")]) == 0
    assert main(["ers", "evaluate", "--data", gen, "--model", str(out / "m6.skops"), "--zero-below", "0",
                 "--cache", cache, "--out", str(out / "eval6")]) == 0
    summary = json.loads((out / "eval6" / "report.json").read_text())["summary"]
    assert summary["features"][-1] == "ERS_empty" and summary["zero_below_steps"] == 0
    assert main(["ers", "evaluate", "--data", gen, "--model", str(out / "m6.skops"),
                 "--cache", str(generation / "no_cache"), "--out", str(out / "eval7")]) == 2
    assert main(["ers", "train", "--data", gen, "--trees", "10", "--scene-map", "--out", str(out / "map.skops")]) == 0
    assert main(["ers", "evaluate", "--data", gen, "--model", str(out / "map.skops"), "--out", str(out / "eval_map")]) == 0
    summary = json.loads((out / "eval_map" / "report.json").read_text())["summary"]
    assert summary["features"] == [*FEATURES, *SCENE_MAP] and summary["same_run_scenes"] == 0
    assert main(["ers", "evaluate", "--data", gen, "--model", str(out / "map.skops"), "--cache", cache,
                 "--retime-brute-force", "2", "--out", str(out / "eval_retimed")]) == 0
    report = json.loads((out / "eval_retimed" / "report.json").read_text())
    retimed = [row["index"] for row in report["scenes"] if row["brute_force_now_s"] is not None]
    assert retimed == [0, 2] and report["summary"]["same_run_scenes"] == 2  # the first and the last
    assert report["summary"]["same_run_speedup"] == pytest.approx(
        np.mean([r["brute_force_now_s"] for r in report["scenes"] if r["index"] in retimed])
        / np.mean([r["estimate_s"] for r in report["scenes"] if r["index"] in retimed]))
    assert "timed in this run on the same 2 scenes" in (out / "eval_retimed" / "table.md").read_text()
    assert main(["ers", "evaluate", "--data", gen, "--model", str(out / "map.skops"), "--retime-brute-force", "1",
                 "--cache", str(generation / "no_cache"), "--out", str(out / "eval8")]) == 2
    assert "--retime-brute-force" in capsys.readouterr().err
    assert main(["ers", "train", "--data", gen, "--scene-map", "--with-empty-ers", "--out", str(out / "y.skops")]) == 2
    assert "pick one" in capsys.readouterr().err
    assert main(["ers", "train", "--data", str(generation / "nowhere"), "--out", str(out / "x.skops")]) == 2
    assert "not an 'ers generate' folder" in capsys.readouterr().err.splitlines()[-1]
    assert main(["ers", "plot", "--data", gen, "--scenes", "9", "--out", str(out / "p2")]) == 2


@pytest.mark.parametrize("step", ["generate", "train", "evaluate", "plot"])
def test_cli_help(step, capsys):
    from lerobot_lang.cli import main

    with pytest.raises(SystemExit) as exit_info:
        main(["ers", step, "--help"])
    assert exit_info.value.code == 0
    assert "examples:" in capsys.readouterr().out


def test_grid_points_layout():
    points = grid_points(3, 0.5)
    assert points.shape == (9, 2) and points[1].tolist() == [0.0, -0.5] and points[3].tolist() == [-0.5, 0.0]
