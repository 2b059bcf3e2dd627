"""LP's metrics and nDTW/SDTW on hand-computed cases (expected values are worked out in the comments)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from lerobot_lang.language import TaskSpec
from lerobot_lang.metrics import (
    LP_PAPER,
    METRICS,
    InteractionResult,
    balls_in_target_rate,
    detection_rate,
    distance_to_target_cm,
    dtw_distance,
    feature_success_rates,
    format_markdown,
    from_env_infos,
    lp_table,
    ndtw,
    pick_success_rate,
    pour_success_rate,
    quantity_difference,
    sdtw,
    sequential_success_rate,
    trajectory_mae,
)


def pick(task_id="t", success=True, detected=True, dist=0.02, **kw) -> InteractionResult:
    return InteractionResult(task_id=task_id, kind="pick", success=success, detected=detected, tcp_to_target=dist, **kw)


def pour(task_id="t", success=True, detected=True, dist=0.02, amount="all", dropped=10, inside=10, **kw):
    return InteractionResult(task_id=task_id, kind="pour", success=success, detected=detected, tcp_to_target=dist,
                             amount=amount, balls_dropped=dropped, balls_in_target=inside, **kw)


# ----------------------------------------------------------------------------------- success rates
def test_pick_and_pour_rates_count_their_own_kind():
    results = [pick(success=True), pick(success=True), pick(success=False), pour(success=True), pour(success=False)]
    assert pick_success_rate(results) == pytest.approx(2 / 3)
    assert pour_success_rate(results) == pytest.approx(1 / 2)


def test_rates_without_interactions_of_a_kind_are_nan():
    assert math.isnan(pour_success_rate([pick()]))
    assert math.isnan(pick_success_rate([]))


def test_seq_needs_both_halves_of_the_same_task():
    results = [
        pick("a", True), pour("a", success=True),    # both -> counts
        pick("b", True), pour("b", success=False),   # pour failed
        pick("c", False), pour("c", success=True),   # pick failed
        pick("d", True),                             # pour never evaluated
    ]
    assert sequential_success_rate(results) == pytest.approx(1 / 4)


def test_dtc_is_over_all_interactions():
    results = [pick(detected=True), pick(detected=False), pour(detected=True), pour(detected=True)]
    assert detection_rate(results) == pytest.approx(3 / 4)


# ----------------------------------------------------------------------------------- balls
def test_pin_counts_a_pour_without_drops_as_zero():
    # 8/10 = 0.8, no drop -> 0, 1/4 = 0.25: mean (0.8 + 0 + 0.25) / 3 = 0.35
    results = [pour(dropped=10, inside=8), pour(dropped=0, inside=0, success=False), pour(dropped=4, inside=1), pick()]
    assert balls_in_target_rate(results) == pytest.approx(0.35)
    assert math.isnan(balls_in_target_rate([pick()]))


def test_qdif_hand_case():
    # shares = balls_in_target / max dropped (10).
    # little: 0.2 (ok), 0.4 (failed), 0.6 (ok) -> mean 0.4;  all: 1.0, 0.8 -> mean 0.9.
    # little hits: 0.2 (|0.2-0.4| < |0.2-0.9|), 0.6 (0.2 < 0.3); 0.4 failed  -> 2/3
    # all hits: 1.0 and 0.8 both nearer 0.9                                  -> 1
    # QDif = (2/3 + 1) / 2 = 5/6
    results = [
        pour(amount="little", dropped=10, inside=2), pour(amount="little", dropped=10, inside=4, success=False),
        pour(amount="little", dropped=10, inside=6), pour(amount="all", dropped=10, inside=10),
        pour(amount="all", dropped=10, inside=8),
    ]
    assert quantity_difference(results) == pytest.approx(5 / 6)


def test_qdif_normalises_by_the_largest_drop_and_uses_group_means():
    # Add a successful "all" pour that dropped only 4 balls, 3 inside: share 3/10 = 0.3.
    # all mean (1.0 + 0.8 + 0.3) / 3 = 0.7; little mean 0.4.
    # all hits: 1.0 (0.3 < 0.6), 0.8 (0.1 < 0.4); 0.3 is nearer little (0.1 < 0.4) -> 2/3
    # little hits: 0.2 (0.2 < 0.5); 0.6 is now nearer all (0.1 < 0.2); 0.4 failed -> 1/3
    # QDif = (1/3 + 2/3) / 2 = 0.5
    results = [
        pour(amount="little", dropped=10, inside=2), pour(amount="little", dropped=10, inside=4, success=False),
        pour(amount="little", dropped=10, inside=6), pour(amount="all", dropped=10, inside=10),
        pour(amount="all", dropped=10, inside=8), pour(amount="all", dropped=4, inside=3),
    ]
    assert quantity_difference(results) == pytest.approx(0.5)


def test_qdif_ties_miss_and_a_missing_group_is_nan():
    # little 0.5 and all 0.5: equal means, so neither pour is strictly nearer its own group.
    assert quantity_difference([pour(amount="little", inside=5), pour(amount="all", inside=5)]) == 0.0
    assert math.isnan(quantity_difference([pour(amount="all"), pour(amount="all", inside=3)]))
    assert math.isnan(quantity_difference([pick()]))


# ----------------------------------------------------------------------------------- MAE
def test_mae_resamples_executed_and_averages_pick_and_pour_means():
    planned = np.zeros((3, 7))
    executed = np.array([[0.0] * 6 + [5.0], [0.2] * 6 + [5.0]])  # resampled: 0, 0.1, 0.2; gripper ignored
    results = [
        pick(planned=planned, executed=executed),               # 0.1
        pick(planned=planned, executed=np.zeros((5, 7))),       # 0.0  -> pick mean 0.05
        pour(planned=np.ones((2, 6)), executed=np.full((4, 6), 1.3)),  # 0.3
        pour(),                                                  # no trajectories: skipped
    ]
    # (0.05 + 0.3) / 2 = 0.175 (the pooled mean would be 0.1333)
    assert trajectory_mae(results) == pytest.approx(0.175)
    assert trajectory_mae(results[:2]) == pytest.approx(0.05)
    assert math.isnan(trajectory_mae([pick(), pour()]))


def test_trajectories_must_cover_six_joints():
    with pytest.raises(ValueError, match="joint trajectory"):
        pick(planned=np.zeros((4, 5)))


# ----------------------------------------------------------------------------------- Dst
def test_dst_is_the_mean_of_the_failure_and_success_means_in_cm():
    # successes 0.02, 0.04 -> 0.03 m; failures 0.10 m -> (0.10 + 0.03) / 2 * 100 = 6.5 cm
    results = [pick(dist=0.02), pour(dist=0.04), pick(success=False, dist=0.10)]
    assert distance_to_target_cm(results) == pytest.approx(6.5)


def test_dst_with_one_group_uses_that_group():
    assert distance_to_target_cm([pick(dist=0.02), pour(dist=0.04)]) == pytest.approx(3.0)
    assert distance_to_target_cm([pick(success=False, dist=0.2)]) == pytest.approx(20.0)
    assert math.isnan(distance_to_target_cm([]))


# ----------------------------------------------------------------------------------- features, table
def test_feature_breakdown_is_over_pours_in_lp_order():
    results = [pour(features="C"), pour(features="C", success=False), pour(features="S"),
               pour(features="None", success=False), pick(features="F")]
    rates = feature_success_rates(results)
    assert list(rates) == ["None", "C", "S", "F", "C+S", "C+F", "S+F", "C+S+F"]
    assert (rates["None"], rates["C"], rates["S"]) == (0.0, 0.5, 1.0)
    assert all(math.isnan(rates[k]) for k in ("F", "C+S", "C+F", "S+F", "C+S+F"))
    assert feature_success_rates(results, "pick")["F"] == 1.0


def test_lp_table_and_markdown():
    results = [pick("a"), pour("a", features="C"), pick("b", success=False, dist=0.1), pour("b", features="S")]
    table = lp_table(results)
    assert list(table) == list(METRICS) == list(LP_PAPER)
    assert (table["Pick"], table["Pour"], table["Seq"], table["Dtc"]) == (0.5, 1.0, 0.5, 1.0)
    assert LP_PAPER["Dst"] == 4.85 and LP_PAPER["S+F"] == 0.70
    text = format_markdown(table, LP_PAPER)
    assert "| Pick | 0.50 | 0.98 |" in text
    assert "| Dst (cm) | 6.00 | 4.85 |" in text  # successes 0.02 m, the failure 0.10 m: (0.10 + 0.02) / 2 * 100
    assert "| MAE (rad) | – | 0.05 |" in text  # no trajectories recorded
    assert "| Pour, None | – | 0.83 |" in text


# ----------------------------------------------------------------------------------- nDTW / SDTW
VLN_P = [(0, 0), (1, 0), (2, 0), (3, 0)]
VLN_R = [(0, 0), (1, 0), (2, 1), (3, 2)]


def test_ndtw_reproduces_the_vln_doctest():
    # facts §5.2: DTW = 0 + 0 + 1 + 2 = 3, nDTW = exp(-3 / (3.0 * 4)) = exp(-0.25) = 0.7788
    assert dtw_distance(VLN_P, VLN_R) == pytest.approx(3.0)
    assert ndtw(VLN_P, VLN_R, d_th=3.0) == pytest.approx(math.exp(-0.25))
    assert round(ndtw(VLN_P, VLN_R, d_th=3.0), 4) == 0.7788
    assert round(sdtw(VLN_P, VLN_R, d_th=3.0), 4) == 0.7788  # ends 2 <= 3 from R's end
    # P[:2] ends at (1,0): 4 grid steps from (3,2), a failure in VLN, so SDTW = 0 ...
    assert sdtw(VLN_P[:2], VLN_R, success=False, d_th=3.0) == 0.0
    # ... but only 2.83 in a straight line, so the Euclidean default end test calls it a success.
    assert sdtw(VLN_P[:2], VLN_R, d_th=3.0) == ndtw(VLN_P[:2], VLN_R, d_th=3.0) > 0.0


def test_ndtw_is_one_for_identical_paths_and_falls_with_deviation():
    line = np.stack([np.linspace(0.5, 0.9, 50), np.zeros(50), np.full(50, 0.2)], axis=1)
    assert ndtw(line, line) == 1.0
    scores = [ndtw(line + [0, offset, 0], line) for offset in (0.01, 0.05, 0.1, 0.3)]
    assert scores == sorted(scores, reverse=True) and scores[-1] < scores[0] < 1.0
    # A parallel copy d_th away matches point for point: DTW = 50 * 0.1, nDTW = exp(-1)
    assert scores[2] == pytest.approx(math.exp(-1))


def test_sdtw_is_zero_for_failures():
    line = np.linspace([0.0, 0.0], [0.4, 0.0], 20)
    assert sdtw(line, line, success=False) == 0.0
    assert sdtw(line, line, success=True) == 1.0
    assert sdtw(line[:10], line) == 0.0  # stops 0.21 m short of the end: beyond d_th = 0.1 m


def test_dtw_rejects_mismatched_dimensions():
    with pytest.raises(ValueError, match="dimensions"):
        dtw_distance(np.zeros((3, 2)), np.zeros((3, 3)))


# ----------------------------------------------------------------------------------- serialisation
def test_json_round_trip():
    original = pour("x", amount="little", dropped=7, inside=5, features="C+S", dist=0.031,
                    planned=np.arange(14.0).reshape(2, 7), executed=np.ones((3, 6)))
    data = json.loads(json.dumps(original.to_dict()))
    restored = InteractionResult.from_dict(data)
    assert restored.to_dict() == original.to_dict()
    np.testing.assert_array_equal(restored.planned, original.planned)
    assert InteractionResult.from_dict(json.loads(json.dumps(pick().to_dict()))).planned is None


# ----------------------------------------------------------------------------------- from_env_infos
def info(**changes) -> dict:
    base = dict(is_success=False, grasped=-1, balls_in_bowls=np.full(6, -1), balls_dropped=0, balls_in_target=0,
                tcp_to_target=0.3, closest_object=0, closest_at_grasp=-1, closest_at_drop=-1, target_index=2,
                pick_done=False, physics_unstable=False)
    return {**base, **changes}


def spec(action, **kw) -> dict:
    return TaskSpec(action=action, target_index=2, **kw).to_dict()


def test_from_env_infos_pick_episode():
    infos = [
        info(tcp_to_target=0.30),
        info(tcp_to_target=0.03, closest_at_grasp=2, grasped=2),                   # gripper closes here
        info(tcp_to_target=0.02, closest_at_grasp=2, grasped=2, pick_done=True, is_success=True),
    ]
    result = from_env_infos("pick", infos, spec("pick", features={"target": "C"}), task_id="ep0")
    assert (result.kind, result.success, result.detected, result.features) == ("pick", True, True, "C")
    assert result.tcp_to_target == pytest.approx(0.03)  # at the grasp, as LP measures it
    assert result.amount is None and result.planned is None


def test_from_env_infos_pick_of_the_wrong_cup():
    infos = [info(), info(closest_at_grasp=1, grasped=1, tcp_to_target=0.25)]
    result = from_env_infos("pick", infos, spec("pick", features={"target": "None"}), task_id="ep1")
    assert (result.success, result.detected) == (False, False)
    assert result.tcp_to_target == pytest.approx(0.25)


def test_from_env_infos_splits_a_pick_pour_episode():
    # cup 2, bowl 4: the env's target switches to the bowl once the pick is done
    infos = [
        info(),
        info(closest_at_grasp=2, grasped=2, tcp_to_target=0.03),
        info(closest_at_grasp=2, grasped=2, pick_done=True, target_index=4, tcp_to_target=0.4),
        info(closest_at_grasp=2, grasped=2, pick_done=True, target_index=4, tcp_to_target=0.06,
             closest_at_drop=4, balls_dropped=1, balls_in_target=1),               # first ball drops
        info(closest_at_grasp=2, grasped=2, pick_done=True, target_index=4, tcp_to_target=0.05,
             closest_at_drop=4, balls_dropped=10, balls_in_target=8, is_success=True),
    ]
    task = spec("pick_pour", bowl_index=4, amount="all", features={"target": "C", "bowl": "S+F"})
    planned = np.zeros((4, 7))
    picked = from_env_infos("pick", infos, task, planned, np.zeros((3, 7)), task_id="ep2")
    poured = from_env_infos("pour", infos, task, task_id="ep2")
    assert (picked.success, picked.detected, picked.features) == (True, True, "C")
    assert picked.tcp_to_target == pytest.approx(0.03)
    assert (poured.success, poured.detected, poured.features, poured.amount) == (True, True, "S+F", "all")
    assert (poured.balls_dropped, poured.balls_in_target) == (10, 8)
    assert poured.tcp_to_target == pytest.approx(0.06)  # at the first drop
    assert sequential_success_rate([picked, poured]) == 1.0


def test_from_env_infos_pour_without_a_drop_falls_back_to_the_last_step():
    infos = [info(pick_done=True, target_index=3, tcp_to_target=0.3),
             info(pick_done=True, target_index=3, tcp_to_target=0.12)]
    result = from_env_infos("pour", infos, spec("pour", amount="little", features={"target": "F"}), task_id="ep3")
    assert (result.success, result.detected, result.balls_dropped) == (False, False, 0)
    assert result.tcp_to_target == pytest.approx(0.12)


def test_from_env_infos_rejects_unknown_kinds_and_empty_rollouts():
    with pytest.raises(ValueError, match="kind"):
        from_env_infos("push", [info()], spec("push"), task_id="e")
    with pytest.raises(ValueError, match="empty"):
        from_env_infos("pick", [], spec("pick"), task_id="e")
