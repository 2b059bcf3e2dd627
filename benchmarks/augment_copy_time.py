"""`augment asor-clutter` with and without lerobot's no-op image embedding pass, back to back on one
dataset (`lerobot_lang/image_embedding.py`): wall seconds of each whole run and whether their data
cells match.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/augment_copy_time.py --root outputs/tables/data/pick_350-fa592e00 --out /tmp/aug_time
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import pyarrow.parquet as pq
from embedding_pass_timing import time_with_and_without_the_skip

from lerobot_lang import image_embedding
from lerobot_lang.augment.asor import augment_asor


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", type=Path, required=True, help="a build sim dataset")
    parser.add_argument("--out", type=Path, required=True, help="scratch folder (replaced)")
    args = parser.parse_args()
    shutil.rmtree(args.out, ignore_errors=True)
    seconds = time_with_and_without_the_skip(lambda out: augment_asor(args.root, out, sprites="sim", seed=0), image_embedding, args.out)
    files = sorted((args.out / "ours" / "data").rglob("*.parquet"))
    same = all(pq.read_table(f).equals(pq.read_table(args.out / "lerobots" / f.relative_to(args.out / "ours"))) for f in files)
    print(f"augment asor-clutter on {args.root}: {seconds['ours']:.1f} s without lerobot's embedding pass, "
          f"{seconds['lerobots']:.1f} s with it; data cells equal: {same}")


if __name__ == "__main__":
    main()
