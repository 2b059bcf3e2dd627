"""Where a training sample's time goes in lerobot's ``LeRobotDataset.__getitem__`` (issue 15, item 2).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/profile_sample_loading.py --root DS [--samples 200]

Reads the same random indices twice, once as single frames and once with the frame pair (t-1, t) that
FCVN's ``observation_delta_indices`` asks for on every ``observation.*`` key, with videos through the
decoded-frame cache. For each it prints the ms per sample and the share of that time spent deep-copying
the Hugging Face ``datasets.Features`` (``Features.copy``), which ``datasets`` does each time lerobot
reads a column (``hf_dataset[key][indices]``, once per delta-indexed key and sample).
"""

import argparse
import cProfile
import json
import pstats
import random
import time


def profile(root: str, indices: list[int], delta: bool) -> dict:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata

    import lerobot_policy_lang  # noqa: F401  (installs the frame_cache video backend)

    meta = LeRobotDatasetMetadata("local/profile", root=root)
    step = 1 / meta.fps
    keys = [k for k in meta.features if k.startswith("observation.")]
    ds = LeRobotDataset("local/profile", root=root, video_backend="frame_cache",
                        delta_timestamps={k: [-step, 0.0] for k in keys} if delta else None)
    for i in indices[:10]:  # warm the frame cache and the arrow tables
        ds[i]
    profiler = cProfile.Profile()
    start = time.perf_counter()
    profiler.enable()
    for i in indices:
        ds[i]
    profiler.disable()
    seconds = time.perf_counter() - start
    stats = pstats.Stats(profiler).stats
    copy = sum(v[3] for k, v in stats.items() if k[2] == "copy" and k[0].endswith("datasets/features/features.py"))
    return {"frame_pairs": delta, "ms_per_sample": round(1000 * seconds / len(indices), 2),
            "features_copy_share": round(copy / seconds, 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", required=True, help="a LeRobot dataset folder")
    parser.add_argument("--samples", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    total = LeRobotDatasetMetadata("local/profile", root=args.root).total_frames
    indices = [random.Random(args.seed).randrange(total) for _ in range(args.samples)]
    for delta in (False, True):
        print(json.dumps({"root": args.root, **profile(args.root, indices, delta)}))


if __name__ == "__main__":
    main()
