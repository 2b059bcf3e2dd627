"""LanguagePolicies' evaluation metrics over a list of :class:`InteractionResult`.

The definitions follow LP's evaluator as it ran (``viz_val_vrep.py``, seed-systems-facts §1.8);
where its code is quirky, each docstring says what LP did and what we do. Rates are fractions in
[0, 1]; a metric with nothing to average over is ``nan``. :data:`LP_PAPER` holds the paper's full
row (§1.9: 100 unseen tasks = 200 interactions) under the same keys as :func:`lp_table`.
"""

from __future__ import annotations

import math

import numpy as np

from .episode import N_JOINTS, InteractionResult

FEATURE_ORDER = ("None", "C", "S", "F", "C+S", "C+F", "S+F", "C+S+F")
METRICS = ("Pick", "Pour", "Seq", "Dtc", "PIn", "QDif", "MAE", "Dst") + FEATURE_ORDER
LP_PAPER = dict(zip(METRICS, (0.98, 0.85, 0.84, 0.94, 0.94, 0.88, 0.05, 4.85,
                              0.83, 0.83, 0.85, 1.00, 0.88, 1.00, 0.70, 0.89), strict=True))
_LABELS = {"Seq": "Seq (pick and pour)", "Dtc": "Dtc (target detected)", "PIn": "PIn (balls in target)",
           "QDif": "QDif (amount)", "MAE": "MAE (rad)", "Dst": "Dst (cm)"}


def _of_kind(results: list[InteractionResult], kind: str) -> list[InteractionResult]:
    return [r for r in results if r.kind == kind]


def _mean(values) -> float:
    values = list(values)
    return float(np.mean(values)) if values else math.nan


def pick_success_rate(results: list[InteractionResult]) -> float:
    """Pick: share of picks that succeeded (the cup grasped, and the closest object at grasp is it)."""
    return _mean(r.success for r in _of_kind(results, "pick"))


def pour_success_rate(results: list[InteractionResult]) -> float:
    """Pour: share of pours that succeeded (> 50 % of the dropped balls in the target bowl, and the
    closest object at the first drop is it)."""
    return _mean(r.success for r in _of_kind(results, "pour"))


def sequential_success_rate(results: list[InteractionResult]) -> float:
    """Seq: share of tasks (distinct ``task_id``) whose pick and pour both succeeded.

    A task with only one of its two interactions evaluated counts as not sequentially successful.
    """
    tasks = {r.task_id for r in results}
    if not tasks:
        return math.nan
    picked = {r.task_id for r in _of_kind(results, "pick") if r.success}
    poured = {r.task_id for r in _of_kind(results, "pour") if r.success}
    return len(picked & poured) / len(tasks)


def detection_rate(results: list[InteractionResult]) -> float:
    """Dtc: share of all interactions whose closest object at grasp / first drop is the target."""
    return _mean(r.detected for r in results)


def attention_accuracy(results: list[InteractionResult]) -> float:
    """Att (ours, not LP's): share of the interactions with an ``attended`` value whose attention argmax
    was the target's detection row. Unlike Dtc it measures the selection alone, not the motion."""
    return _mean(r.attended for r in results if r.attended is not None)


def balls_in_target_rate(results: list[InteractionResult]) -> float:
    """PIn: mean over pours of balls_in_target / balls_dropped.

    A pour that dropped no ball counts as 0, as in LP's ``averageBallSuccessPerTask``.
    """
    return _mean(r.balls_in_target / r.balls_dropped if r.balls_dropped else 0.0
                 for r in _of_kind(results, "pour"))


def quantity_difference(results: list[InteractionResult]) -> float:
    """QDif: how well successful pours poured the asked-for amount.

    As LP computes it: each pour's balls in the target, divided by the largest ``balls_dropped`` over
    all pours, is its poured share. The "little" and the "all" pours each form a group with the mean
    share of all its pours (successful or not). A pour is a hit if it succeeded and its share is
    strictly nearer its own group's mean than the other's; QDif is the mean of the two groups' hit
    rates (hits / all pours of the group). ``nan`` unless both groups have pours; pours without an
    amount are ignored.

    LP's code gates the "little" hits on the *pick* of the same task succeeding (``p1_names``), which
    reads as a slip; we gate both groups on the pour itself.
    """
    pours = _of_kind(results, "pour")
    scale = max((r.balls_dropped for r in pours), default=0) or 1
    groups = {a: [r for r in pours if r.amount == a] for a in ("little", "all")}
    if not all(groups.values()):
        return math.nan
    shares = {a: [r.balls_in_target / scale for r in group] for a, group in groups.items()}
    centre = {a: np.mean(s) for a, s in shares.items()}
    rates = []
    for own, other in (("little", "all"), ("all", "little")):
        hits = [r.success and abs(s - centre[own]) < abs(s - centre[other]) for r, s in zip(groups[own], shares[own], strict=True)]
        rates.append(np.mean(hits))
    return float(np.mean(rates))


def resample(trajectory: np.ndarray, length: int) -> np.ndarray:
    """Linearly interpolate a (T, D) trajectory to ``length`` rows over a common [0, 1] time axis
    (LP's ``interpolateTrajectory``)."""
    source = np.linspace(0.0, 1.0, len(trajectory))
    target = np.linspace(0.0, 1.0, length)
    return np.stack([np.interp(target, source, column) for column in trajectory.T], axis=1)


def interaction_mae(planned: np.ndarray, executed: np.ndarray) -> float:
    """Mean |planned − executed| over the 6 arm joints (rad), ``executed`` resampled to the planned length."""
    joints = planned[:, :N_JOINTS]
    return float(np.mean(np.abs(joints - resample(executed[:, :N_JOINTS], len(joints)))))


def trajectory_mae(results: list[InteractionResult]) -> float:
    """MAE (rad): :func:`interaction_mae` averaged over the picks, over the pours, then over the two.

    In radians although LP's README table prints "°" (§1.8). LP's ``planned`` is the scripted expert
    plan for the same scene and its "executed" is the policy's commanded next states, so pass the
    policy's actions for a like-for-like number. Interactions without both trajectories are skipped;
    with only one kind present, that kind's mean is returned.
    """
    per_kind = [_mean(interaction_mae(r.planned, r.executed) for r in _of_kind(results, kind)
                      if r.planned is not None and r.executed is not None) for kind in ("pick", "pour")]
    return _mean(m for m in per_kind if not math.isnan(m))


def distance_to_target_cm(results: list[InteractionResult]) -> float:
    """Dst (cm): the mean of (mean ``tcp_to_target`` over failed interactions) and (over successful ones), × 100.

    This is the definition in LP's LaTeX row, the one the paper reports; its terminal print shows
    (failures − successes) × 100 instead (§1.8). When every interaction succeeded LP sets the failure
    mean to 0 (halving Dst); we average only the groups that have members.

    LP's distance is planar (TCP xy to the target's xy). From ``lang_tabletop`` infos it is the env's
    ``lp_distance_xy``: the TCP for picks, and for pours the first dropped ball (our pour holds the
    grasp point beside the bowl, so the TCP itself would be ~10 cm off by design).
    """
    groups = ([r.tcp_to_target for r in results if not r.success], [r.tcp_to_target for r in results if r.success])
    return 100.0 * _mean(np.mean(g) for g in groups if g)


def feature_success_rates(results: list[InteractionResult], kind: str = "pour") -> dict[str, float]:
    """Success rate of ``kind`` interactions per description-feature code (LP reports it for pours),
    in LP's column order None, C, S, F, C+S, C+F, S+F, C+S+F; ``nan`` for a code never used."""
    chosen = _of_kind(results, kind)
    return {code: _mean(r.success for r in chosen if r.features == code) for code in FEATURE_ORDER}


def lp_table(results: list[InteractionResult]) -> dict[str, float]:
    """All of LP's metrics, keyed as :data:`METRICS` (the columns of LP's LaTeX row)."""
    return {
        "Pick": pick_success_rate(results),
        "Pour": pour_success_rate(results),
        "Seq": sequential_success_rate(results),
        "Dtc": detection_rate(results),
        "PIn": balls_in_target_rate(results),
        "QDif": quantity_difference(results),
        "MAE": trajectory_mae(results),
        "Dst": distance_to_target_cm(results),
        **feature_success_rates(results, "pour"),
    }


def format_markdown(ours: dict[str, float], paper: dict[str, float] = LP_PAPER) -> str:
    """A Markdown table, one metric a row, with our value beside the paper's (2 decimals, "–" for none)."""
    keys = list(ours) + [k for k in paper if k not in ours]
    rows = ["| Metric | Ours | Paper |", "|---|---:|---:|"]
    for key in keys:
        label = f"Pour, {key}" if key in FEATURE_ORDER else _LABELS.get(key, key)
        rows.append(f"| {label} | {_cell(ours.get(key))} | {_cell(paper.get(key))} |")
    return "\n".join(rows) + "\n"


def _cell(value) -> str:
    return "–" if value is None or math.isnan(value) else f"{value:.2f}"
