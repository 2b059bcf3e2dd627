"""Error metrics of an ERS estimate (seed 001, eqs. 3.6-3.7, Types 1-3) and the per-obstacle-count table."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Table 3.1 of the seed (JACO in V-REP, 700 test scenes): ARE per number of obstacles.
PAPER_ARE = {1: 0.0276, 2: 0.0343, 3: 0.0395, 4: 0.0435, 5: 0.0471, 6: 0.0507, 7: 0.0544, 8: 0.0571, 9: 0.0602}
PAPER_ARE_AVERAGE = 0.0458


def relevant_points(actual: np.ndarray, estimated: np.ndarray) -> np.ndarray:
    """Eq. 3.6: P = {p | ERS_est(p) > 0 or ERS_act(p) > 0}, as a boolean mask."""
    return (np.asarray(estimated) > 0) | (np.asarray(actual) > 0)


def average_relevant_error(actual: np.ndarray, estimated: np.ndarray) -> float:
    """Eq. 3.7: mean |ERS_est - ERS_act| over P (0 when P is empty)."""
    actual, estimated = np.asarray(actual, dtype=float), np.asarray(estimated, dtype=float)
    mask = relevant_points(actual, estimated)
    return float(np.abs(estimated - actual)[mask].mean()) if mask.any() else 0.0


def error_types(actual: np.ndarray, estimated: np.ndarray) -> dict[str, int]:
    """Counts of the seed's error types: 1 both > 0 but different; 2 act > 0, est = 0; 3 act = 0, est > 0."""
    actual, estimated = np.asarray(actual, dtype=float), np.asarray(estimated, dtype=float)
    return {"type1": int(np.sum((actual > 0) & (estimated > 0) & (actual != estimated))),
            "type2": int(np.sum((actual > 0) & (estimated == 0))),
            "type3": int(np.sum((actual == 0) & (estimated > 0)))}


@dataclass
class ChoiceResult:
    """The base position chosen by argmax ERS_est, judged by the brute-force ERS."""

    actual_at_choice: float  # ERS_act at the chosen point
    actual_best: float  # max ERS_act
    distance: float  # m, chosen point to the nearest brute-force optimum


def chosen_position(actual: np.ndarray, estimated: np.ndarray, points: np.ndarray) -> ChoiceResult:
    """p_opt = argmax_p ERS_est (eq. 3.4) against the brute-force argmax set."""
    actual = np.asarray(actual, dtype=float)
    choice = int(np.argmax(estimated))
    optima = points[actual == actual.max()]
    return ChoiceResult(actual_at_choice=float(actual[choice]), actual_best=float(actual.max()),
                        distance=float(np.min(np.linalg.norm(optima - points[choice], axis=1))))


def table_by_obstacle_count(rows: list[dict]) -> list[dict]:
    """Aggregate per-scene rows (n_obstacles, are, type1-3, ...) into Table 3.1's shape, paper beside."""
    out = []
    for n in sorted({r["n_obstacles"] for r in rows}):
        group = [r for r in rows if r["n_obstacles"] == n]
        out.append({"n_obstacles": n, "count": len(group), "are": float(np.mean([r["are"] for r in group])),
                    "paper_are": PAPER_ARE.get(n),
                    **{t: int(sum(r[t] for r in group)) for t in ("type1", "type2", "type3")}})
    return out


def format_table(table: list[dict], rows: list[dict]) -> str:
    """Markdown: Table 3.1 with our ARE beside the paper's, the error types and the average."""
    lines = ["| obstacles | scenes | ARE (ours) | ARE (paper) | Type 1 | Type 2 | Type 3 |",
             "|---|---|---|---|---|---|---|"]
    for t in table:
        paper = f"{t['paper_are']:.4f}" if t["paper_are"] is not None else "-"
        lines.append(f"| {t['n_obstacles']} | {t['count']} | {t['are']:.4f} | {paper} | {t['type1']} | {t['type2']} | {t['type3']} |")
    average = float(np.mean([r["are"] for r in rows])) if rows else float("nan")
    lines.append(f"| **average** | {len(rows)} | **{average:.4f}** | {PAPER_ARE_AVERAGE:.4f} | "
                 f"{sum(r['type1'] for r in rows)} | {sum(r['type2'] for r in rows)} | {sum(r['type3'] for r in rows)} |")
    return "\n".join(lines)
