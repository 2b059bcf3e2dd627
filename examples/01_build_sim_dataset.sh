#!/usr/bin/env bash
# Build a LeRobot v3.0 dataset of scripted-expert demos in the lang_tabletop sim, then load it with
# lerobot's own LeRobotDataset and print one frame's keys, shapes and task sentence.
#
#   bash examples/01_build_sim_dataset.sh [OUT]            # default OUT: data/tabletop_pick
#   EPISODES=2 CAMERA=64x64 bash examples/01_build_sim_dataset.sh /tmp/pick
set -euo pipefail

OUT=${1:-data/tabletop_pick}
TASK=${TASK:-pick}                 # pick | pour | pick_pour | push
EPISODES=${EPISODES:-20}           # successful demos to keep (failed expert rollouts are re-drawn)
CAMERA=${CAMERA:-128x128}          # HxW of observation.images.top
SEED=${SEED:-0}                    # same seed, same demos
WORKERS=${WORKERS:-2}              # worker processes
REPO_ID=${REPO_ID:-local/$(basename "$OUT")}

# Add e.g. `--protocol clutter=3 --protocol illumination` for perturbed scenes (see --help).
# --overwrite replaces an earlier build at OUT (only once the new one is complete).
lerobot-lang build sim --task "$TASK" --episodes "$EPISODES" --seed "$SEED" --camera-size "$CAMERA" \
  --workers "$WORKERS" --repo-id "$REPO_ID" --out "$OUT" --overwrite

# Load it like any LeRobot dataset. video_backend="pyav" works without system FFmpeg libraries.
python - "$REPO_ID" "$OUT" <<'PY'
import sys

from lerobot.datasets.lerobot_dataset import LeRobotDataset

repo_id, root = sys.argv[1:]
ds = LeRobotDataset(repo_id, root=root, video_backend="pyav")
print(f"{repo_id}: {ds.num_episodes} episodes, {ds.num_frames} frames at {ds.fps} fps")
frame = ds[0]
for key, value in frame.items():
    if hasattr(value, "shape"):  # tensors: images are (C, H, W) floats in [0, 1]
        shown = f"{str(value.dtype).removeprefix('torch.')} {tuple(value.shape)}"
    elif isinstance(value, list):  # LeRobot's language columns: one dict per row
        shown = f"{len(value)} rows, styles {sorted({row['style'] for row in value})}"
    else:
        shown = repr(value)
    print(f"  {key:28s} {shown}")
print("task:", frame["task"])
PY
