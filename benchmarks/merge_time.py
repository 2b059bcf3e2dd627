"""``merge_datasets`` (DAgger's aggregate, sharded builds) with and without lerobot's no-op image
embedding pass, back to back on the same datasets (`lerobot_lang/image_embedding.py`): wall seconds of
each and whether the merged data parquet is byte for byte the same.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/merge_time.py --roots outputs/three_arms_asor_ia/data/pick_350_dart0.02 \\
        outputs/three_arms_rvlnbert45/data/pick_dagger.dagger/round_1/rollouts --out /tmp/merge_time
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from embedding_pass_timing import time_with_and_without_the_skip

from dataset_builders import writer


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--roots", type=Path, nargs="+", required=True, help="datasets of the same features")
    parser.add_argument("--out", type=Path, required=True, help="scratch folder (replaced)")
    args = parser.parse_args()
    shutil.rmtree(args.out, ignore_errors=True)
    seconds = time_with_and_without_the_skip(lambda out: writer.merge_datasets(args.roots, out, "local/merge_time"), writer, args.out)
    files = sorted((args.out / "ours" / "data").rglob("*.parquet"))
    same = all(f.read_bytes() == (args.out / "lerobots" / f.relative_to(args.out / "ours")).read_bytes() for f in files)
    print(f"merge of {len(args.roots)} datasets: {seconds['ours']:.1f} s without lerobot's embedding pass, "
          f"{seconds['lerobots']:.1f} s with it; data parquet byte for byte the same: {same}")


if __name__ == "__main__":
    main()
