"""Builder speed: our shared writer's frames/s next to a bare ``LeRobotDataset.add_frame`` /
``save_episode`` loop writing the same frames (same features, codec and encoder settings), in one run.
Also the end-to-end ``build_sim`` rate, where the simulator and expert dominate.

    .venv/bin/python benchmarks/bench_builder.py [--episodes 8] [--task pick_pour]

Prints one JSON line.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from lerobot.configs import RGBEncoderConfig
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from dataset_builders.sim import build_sim
from dataset_builders.writer import (
    MAX_EPISODE_FRAMES,
    default_video_codec,
    features_from_record,
    write_dataset,
)
from lerobot_lang.envs import ENV_FPS
from lerobot_lang.envs.rollout import collect_episode


def bare_lerobot_loop(records, root: Path, features: dict, codec: str) -> None:
    ds = LeRobotDataset.create(repo_id="local/bare", fps=ENV_FPS, features=features, root=root, use_videos=True,
                               video_backend="pyav", rgb_encoder=RGBEncoderConfig(vcodec=codec),
                               streaming_encoding=True, encoder_queue_maxsize=MAX_EPISODE_FRAMES)
    for rec in records:
        for t in range(rec.length):
            ds.add_frame({key: value[t] for key, value in rec.frames.items()} | {"task": rec.task})
        ds.save_episode()
    ds.finalize()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--task", default="pick_pour")
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_builder_"))

    t0 = time.perf_counter()
    records = [collect_episode(args.task, seed) for seed in range(args.episodes)]
    t_sim = time.perf_counter() - t0
    frames = sum(r.length for r in records)
    features = features_from_record(records[0])
    codec = default_video_codec(features)

    t0 = time.perf_counter()
    bare_lerobot_loop(records, tmp / "bare", features, codec)
    t_bare = time.perf_counter() - t0

    t0 = time.perf_counter()
    write_dataset(records, tmp / "ours", repo_id="local/ours", fps=ENV_FPS, build_command="bench_builder.py")
    t_ours = time.perf_counter() - t0

    t0 = time.perf_counter()
    report = build_sim(args.task, args.episodes, 0, tmp / "e2e")
    t_e2e = time.perf_counter() - t0

    print(json.dumps({
        "task": args.task, "episodes": args.episodes, "frames": frames, "video_codec": codec,
        "bare_lerobot_writer_fps": round(frames / t_bare, 1),
        "our_writer_fps": round(frames / t_ours, 1),
        "ratio_ours_to_bare": round(t_bare / t_ours, 3),
        "sim_and_expert_fps": round(frames / t_sim, 1),
        "build_sim_end_to_end_fps": round(report.frames / t_e2e, 1),
    }))


if __name__ == "__main__":
    main()
