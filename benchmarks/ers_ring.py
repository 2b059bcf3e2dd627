"""Is the empty-scene ERS a ring? CDGT(p, {}) at several distances and bearings, for both approach frames.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/ers_ring.py --radii 0.3 0.4 0.5 0.6 0.7 0.8 --bearings 16

The seed's five features (L1, L2, theta, L3, force field) are invariant to turning a scene about the
cup, so they can only represent a brute force whose obstacle-free map depends on the distance alone
(Fig. 3.3: "the ERS has a ring shape"). For each approach frame (``ErsConfig.approach_frame``) this
prints, per distance, the mean CDGT over the bearings and its spread (standard deviation, max - min):
a spread of 0 is a perfect ring. Points sit at equal distances on rays from the cup, so no grid
rounding enters. Work is split over ``--workers`` processes.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import time

import numpy as np


def point_cdgt(args) -> tuple[str, float, float, int]:
    """(frame, radius, bearing, CDGT in the empty scene) of one base position."""
    from lerobot_lang.ers import cdgt
    from lerobot_lang.ers.scene import ErsScene

    frame, radius, bearing = args
    config = cdgt.ErsConfig(approach_frame=frame)
    checker = cdgt.ArmChecker(ErsScene(seed=0, obstacles=()))
    ik = cdgt.GraspIK(checker.model, config.ik_iters)
    planner = cdgt.Planner(checker, config.plan_time)
    xy = radius * np.array([np.cos(bearing), np.sin(bearing)])
    _, _, solution, _ = cdgt._empty_point(checker, ik, planner, xy, cdgt.point_approaches(config, xy),
                                          cdgt.reach_radius(checker), cdgt.home(config, xy))
    return frame, radius, bearing, int((solution >= 0).sum())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--radii", type=float, nargs="+", default=[0.3, 0.4, 0.5, 0.6, 0.7, 0.8])
    parser.add_argument("--bearings", type=int, default=16, help="bearings per radius, evenly spaced (default 16)")
    parser.add_argument("--frames", nargs="+", default=["world", "bearing"])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", help="also write the per-point CDGT here")
    args = parser.parse_args()

    # an offset keeps the bearings off the world approaches' own 45 deg lattice
    bearings = 2 * np.pi * (np.arange(args.bearings) + 0.3) / args.bearings
    jobs = [(f, r, float(b)) for f in args.frames for r in args.radii for b in bearings]
    start = time.perf_counter()
    with mp.get_context("fork").Pool(args.workers) as pool:
        rows = pool.map(point_cdgt, jobs, chunksize=1)
    print(f"{len(jobs)} base positions in {time.perf_counter() - start:.0f} s ({args.workers} workers)")
    print("| frame | distance (m) | mean CDGT | std over bearings | max - min |")
    print("|---|---:|---:|---:|---:|")
    summary = {}
    for frame in args.frames:
        for r in args.radii:
            values = np.array([c for f, rr, _, c in rows if f == frame and rr == r])
            summary[f"{frame}@{r}"] = values.tolist()
            print(f"| {frame} | {r:.2f} | {values.mean():.2f} | {values.std():.2f} | {values.max() - values.min()} |")
        spread = np.mean([np.std(summary[f"{frame}@{r}"]) for r in args.radii])
        print(f"| {frame} | **all** | | **{spread:.2f}** (mean std) | |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": rows, "bearings": bearings.tolist()}, f)


if __name__ == "__main__":
    main()
