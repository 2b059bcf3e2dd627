"""Throughput of ``lerobot-lang build languagepolicies``: sub-task files/s and frames/s.

Makes N copies of the real LP sample pair (``../shared/fixtures/languagepolicies_sample``) with
distinct scene ids in a temp dir, converts them with ``--workers`` 1 and 2 (each build timed end to
end, including lerobot's import and finalisation), and projects the time for the full LP raw set
(44,890 sub-task files, facts §1.10) from the files/s measured. The CPU seconds (this process and
its shard workers) are printed too: on a shared machine the wall time depends on the load, so the
2-core projection also comes from CPU time / 2. Run from the repo root:

    nice -n 10 .venv/bin/python benchmarks/bench_lp_converter.py --pairs 20 --workers 1 2
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import tempfile
import time
from pathlib import Path

SAMPLE = Path(__file__).resolve().parents[2] / "shared" / "fixtures" / "languagepolicies_sample"  # ../shared of the repo
PAIR = ("0grm2RA9ZnK_1.json", "0grm2RA9ZnK_2.json")
FULL_DATASET_FILES = 44_890


def make_source(folder: Path, pairs: int) -> int:
    """``pairs`` copies of the sample pair, scene ids ``bench0000..``; returns the number of frames."""
    frames = 0
    for name in PAIR:
        data = json.loads((SAMPLE / name).read_text())
        frames += len(data["state/raw"]) * pairs
        for k in range(pairs):
            scene = f"bench{k:04d}"
            text = json.dumps({**data, "name": scene})
            (folder / name.replace("0grm2RA9ZnK", scene)).write_text(text)
    return frames


def cpu_seconds() -> float:
    """User + system CPU time of this process and its finished children (the shard workers)."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pairs", type=int, default=20, help="copies of the pick+pour pair (default 20)")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="worker counts to time")
    args = parser.parse_args()
    from dataset_builders.languagepolicies import build_languagepolicies
    from dataset_builders.scaleout import ScaleOut

    work = Path(tempfile.mkdtemp(prefix="bench_lp_"))
    try:
        src = work / "src"
        src.mkdir()
        frames = make_source(src, args.pairs)
        files = 2 * args.pairs
        print(f"{files} sub-task files, {frames} frames ({src})")
        for workers in args.workers:
            started, cpu_started = time.monotonic(), cpu_seconds()
            build_languagepolicies(src, work / f"out{workers}", scale=ScaleOut(workers=workers))
            seconds, cpu = time.monotonic() - started, cpu_seconds() - cpu_started
            projected = FULL_DATASET_FILES / (files / seconds)
            # the LP builder forks datatrove's workers from this process (dataset_builders.shards, fork_workers):
            # their CPU time is this process's children's, counted once the pool has joined them
            by_cpu = f"{FULL_DATASET_FILES * cpu / files / 2 / 3600:.1f} h from CPU time on 2 free cores"
            print(f"workers={workers}: {seconds:.1f} s wall, {cpu:.1f} CPU s; {files / seconds:.2f} files/s, "
                  f"{frames / seconds:.0f} frames/s (wall); full LP set ({FULL_DATASET_FILES} files) projected "
                  f"{projected / 3600:.1f} h at this wall rate, {by_cpu}")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
