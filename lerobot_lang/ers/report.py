"""``ers evaluate``: the estimator against brute-force test labels, per scene and per obstacle count."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from lerobot_lang.ers.cdgt import GraspTable, scene_cdgt
from lerobot_lang.ers.dataset import (
    load_generation_config,
    load_labels,
    preload_simulators,
)
from lerobot_lang.ers.estimator import ErsEstimator
from lerobot_lang.ers.evaluate import (
    average_relevant_error,
    chosen_position,
    error_types,
    format_table,
    table_by_obstacle_count,
)
from lerobot_lang.ers.io import atomic_write_bytes, atomic_write_json
from lerobot_lang.ers.scene import grid_points


def estimate_scene(estimator: ErsEstimator, scene, points: np.ndarray,
                   empty_ers: np.ndarray | None = None, repeats: int = 3) -> tuple[np.ndarray, float]:
    """ERS_est for every grid point, and the seconds it took (features + trees in one call), best of ``repeats``."""
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        est = estimator.estimate(scene, points, empty_ers)
        best = min(best, time.perf_counter() - start)
    return est, best


def spread(n_items: int, n: int) -> list[int]:
    """``n`` positions spread evenly over ``n_items`` (the first and the last included; all if n >= n_items)."""
    if n <= 0 or n_items == 0:
        return []
    return sorted(set(np.linspace(0, n_items - 1, min(n, n_items)).round().astype(int).tolist()))


def brute_force_now(labels: list, table: GraspTable | None, n: int) -> dict[int, float]:
    """The brute force re-run in this process on ``n`` of the labels spread over the folder (the
    generators' obstacle counts cycle with the index): label index -> seconds. The labels' own seconds
    were timed when they were made, under whatever shared the cores then."""
    from tqdm import tqdm

    if n <= 0:
        return {}
    if table is None:
        raise ValueError("re-timing the brute force needs the empty-scene grasp table")
    preload_simulators()
    chosen = [labels[i] for i in spread(len(labels), n)]
    return {label.index: scene_cdgt(label.scene, table).seconds
            for label in tqdm(chosen, desc="brute force, re-timed", unit="scene")}


def evaluate_folder(folder: Path, estimator: ErsEstimator, empty_ers: np.ndarray | None = None,
                    empty_table: GraspTable | None = None, retime: int = 0) -> dict:
    """Per-scene ARE, error types, timings and chosen positions, plus Table 3.1's aggregation; with
    ``retime`` N, the brute force re-run on N scenes after the estimator, for a speed-up of one run."""
    from tqdm import tqdm

    config, _ = load_generation_config(folder)
    points = grid_points(config.grid_n, config.grid_half)
    labels = load_labels(folder)
    rows = []
    for label in tqdm(labels, desc="evaluating", unit="scene"):
        est, seconds = estimate_scene(estimator, label.scene, points, empty_ers)
        choice = chosen_position(label.ers, est, points)
        rows.append({"index": label.index, "n_obstacles": label.n_obstacles,
                     "are": average_relevant_error(label.ers, est), **error_types(label.ers, est),
                     "brute_force_s": label.seconds, "estimate_s": seconds, "planned": label.planned,
                     "ers_act_at_choice": choice.actual_at_choice, "ers_act_best": choice.actual_best,
                     "choice_distance_m": choice.distance})
    now = brute_force_now(labels, empty_table, retime)
    for row in rows:
        row["brute_force_now_s"] = now.get(row["index"])
    table = table_by_obstacle_count(rows)
    brute, fast = np.array([r["brute_force_s"] for r in rows]), np.array([r["estimate_s"] for r in rows])
    summary = {
        "scenes": len(rows), "grid": config.grid_n, "approaches": 2 * config.n_azimuth + 1,
        "are_average": float(np.mean([r["are"] for r in rows])),
        "brute_force_s_mean": float(brute.mean()), "estimate_s_mean": float(fast.mean()),
        "speedup_of_means": float(brute.mean() / fast.mean()),
        "choice_feasible_share": float(np.mean([r["ers_act_at_choice"] > 0 for r in rows])),
        "choice_ers_act_mean": float(np.mean([r["ers_act_at_choice"] for r in rows])),
        "best_ers_act_mean": float(np.mean([r["ers_act_best"] for r in rows])),
        "choice_distance_m_mean": float(np.mean([r["choice_distance_m"] for r in rows])),
        "train_samples": estimator.n_train, "features": list(estimator.feature_names),
        "zero_below_steps": estimator.zero_below_steps,
        **same_run_speedup(rows),
    }
    return {"summary": summary, "by_obstacles": table, "scenes": rows, "markdown": format_table(table, rows)}


def same_run_speedup(rows: list[dict]) -> dict:
    """Brute force and estimator timed in this run on the same scenes (the re-timed ones): means and ratio."""
    timed = [r for r in rows if r["brute_force_now_s"] is not None]
    if not timed:
        return {"same_run_scenes": 0}
    brute, fast = np.mean([r["brute_force_now_s"] for r in timed]), np.mean([r["estimate_s"] for r in timed])
    return {"same_run_scenes": len(timed), "same_run_brute_force_s_mean": float(brute),
            "same_run_estimate_s_mean": float(fast), "same_run_speedup": float(brute / fast)}


def write_report(out: Path, report: dict) -> None:
    out = Path(out)
    atomic_write_json(out / "report.json", {k: v for k, v in report.items() if k != "markdown"})
    s = report["summary"]
    text = (report["markdown"] + "\n\n"
            f"brute force {s['brute_force_s_mean']:.2f} s/scene (timed when labelled), estimator {1e3 * s['estimate_s_mean']:.2f} ms/scene "
            f"({s['speedup_of_means']:.0f}x); argmax ERS_est is feasible in {100 * s['choice_feasible_share']:.0f} % of "
            f"scenes, ERS_act there {s['choice_ers_act_mean']:.3f} vs best {s['best_ers_act_mean']:.3f}, "
            f"{s['choice_distance_m_mean']:.3f} m from the nearest optimum\n")
    if s["same_run_scenes"]:
        text += (f"timed in this run on the same {s['same_run_scenes']} scenes: brute force "
                 f"{s['same_run_brute_force_s_mean']:.2f} s/scene, estimator {1e3 * s['same_run_estimate_s_mean']:.2f} "
                 f"ms/scene ({s['same_run_speedup']:.0f}x)\n")
    atomic_write_bytes(out / "table.md", text.encode())
    report["markdown"] = text
