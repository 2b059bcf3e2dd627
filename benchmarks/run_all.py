"""Run the quick benchmarks of this folder (the ones that need no trained checkpoint and no prepared
dataset) at small sizes, one after the other, and say where each one's output went.

    .venv/bin/python benchmarks/run_all.py                  # what `make bench` runs (a few minutes)
    .venv/bin/python benchmarks/run_all.py --full           # the scripts' own default sizes (RESULTS.md)
    .venv/bin/python benchmarks/run_all.py --only bench_env --only bench_lp_latency --out /tmp/bench

Each script's stdout (its result lines, mostly JSON) goes to OUT/<script>.out and its stderr to
OUT/<script>.log. Timing benchmarks meant for one core run under ``taskset -c 0`` where it exists.
The other scripts need inputs made first (see their docstrings):

* asor_reconstructions.py: trained tfa / asor_ia / asor_ea checkpoints and an ASOR-augmented dataset
* fcvn_val_loss.py, mse_curves.py, next_command_error.py: policy checkpoints and a held-out dataset
* ers_leaf_size.py, ers_repeatability.py: an ERS data set from ``lerobot-lang ers``
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
FIXTURES = REPO.parent / "shared" / "fixtures"  # the real LP sample pair and ASOR's cut-outs

# (script, small-size arguments, pinned to one core, fixture it reads or None)
QUICK = [
    ("bench_env", ["--steps", "200", "--task", "pick"], True, None),
    ("bench_builder", ["--episodes", "2", "--task", "pick"], False, None),
    ("expert_success", ["--scenes", "4", "--workers", "2"], False, None),
    ("bench_augment", ["--episodes", "4", "--frames", "50", "--repeats", "2"], True, "asor_objects_grid"),
    ("bench_lp_converter", ["--pairs", "4", "--workers", "1", "2"], False, "languagepolicies_sample"),
    ("bench_lp_latency", ["--steps", "50"], True, None),
    ("bench_fcvn_rvlnbert_latency", ["--steps", "50"], True, None),
]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=REPO / "outputs" / "bench" / "quick", metavar="DIR",
                        help="where the outputs go (default outputs/bench/quick)")
    parser.add_argument("--only", action="append", choices=[name for name, *_ in QUICK], metavar="NAME",
                        help="run only this script (repeatable)")
    parser.add_argument("--full", action="store_true", help="use each script's default sizes instead of small ones")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    pin = ["taskset", "-c", "0"] if shutil.which("taskset") else []
    summary, failed = [], 0
    for name, small, one_core, fixture in QUICK:
        if args.only and name not in args.only:
            continue
        out, log = args.out / f"{name}.out", args.out / f"{name}.log"
        if fixture is not None and not (FIXTURES / fixture).is_dir():
            summary.append(f"  {name:28s} not run: it reads {FIXTURES / fixture}, which is missing")
            continue
        command = [*(pin if one_core else []), sys.executable, str(HERE / f"{name}.py"), *([] if args.full else small)]
        print(f"[bench] {' '.join(command)}", flush=True)
        started = time.monotonic()
        with out.open("w") as stdout, log.open("w") as stderr:
            code = subprocess.run(command, cwd=REPO, stdout=stdout, stderr=stderr, check=False).returncode
        seconds = time.monotonic() - started
        if code == 0:
            summary.append(f"  {name:28s} ok in {seconds:4.0f}s  -> {out}")
            print(out.read_text().rstrip(), flush=True)
        else:
            failed += 1
            summary.append(f"  {name:28s} FAILED (exit {code}) in {seconds:.0f}s  -> see {log}")
    print("\nbenchmarks (" + ("default" if args.full else "small") + " sizes):\n" + "\n".join(summary))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
