"""Scripted-expert success over N seeded scenes per task (the foundation's acceptance: >= 98 % for pick
and pour, >= 95 % for pick_pour and push).

    .venv/bin/python benchmarks/expert_success.py --scenes 100 --workers 2 [--task pick ...] [--protocol ...]

Scene i uses seed i, exactly as ``lerobot-lang build sim --seed 0`` draws its first attempts. Prints
one JSON line per task with the success rate and the failed seeds.
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor

from lerobot_lang.envs import TASKS, parse_protocols
from lerobot_lang.envs.rollout import collect_episode


def run_one(args: tuple[str, int, list[str]]) -> tuple[int, bool, int, str | None]:
    task, seed, protocol = args
    rec = collect_episode(task, seed, protocol=parse_protocols(protocol))
    return seed, rec.success, rec.length, rec.info.get("failure")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenes", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--task", action="append", choices=TASKS, help="default: all tasks")
    parser.add_argument("--protocol", action="append", default=[], help="e.g. clutter=2, disturbance=move")
    args = parser.parse_args()
    with ProcessPoolExecutor(args.workers) as pool:
        for task in args.task or TASKS:
            t0 = time.perf_counter()
            results = list(pool.map(run_one, [(task, s, args.protocol) for s in range(args.scenes)]))
            ok = [r for r in results if r[1]]
            print(json.dumps({
                "task": task, "protocol": args.protocol, "scenes": args.scenes,
                "success_rate": round(len(ok) / args.scenes, 3),
                "failed_seeds": [r[0] for r in results if not r[1]],
                "mean_length": round(sum(r[2] for r in results) / len(results), 1),
                "seconds": round(time.perf_counter() - t0, 1),
            }), flush=True)


if __name__ == "__main__":
    main()
