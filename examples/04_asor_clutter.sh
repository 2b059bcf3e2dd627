#!/usr/bin/env bash
# Add ASOR's synthetic-clutter streams (O_DA, O_E, O_EA, O_EAC) to a copy of any LeRobot v3 dataset,
# pasting RGBA cut-outs; then the same on a sim dataset with sprites rendered by the sim itself.
#
#   bash examples/04_asor_clutter.sh DS SPRITES [OUT]
#     DS       any LeRobot dataset; episode EMPTY_EPISODE (default 0) shows the empty table
#     SPRITES  a folder of <object>/<cell>.png cut-outs (ASOR's objects_grid/proccessed layout)
#     OUT      the augmented copy (default: DS_asor)
#   CAMERA_KEY=observation.images.wrist bash examples/04_asor_clutter.sh data/my_robot cutouts/
set -euo pipefail

DS=${1:?usage: $0 DS SPRITES [OUT]}
SPRITES=${2:?usage: $0 DS SPRITES [OUT]}
OUT=${3:-${DS%/}_asor}
EMPTY_EPISODE=${EMPTY_EPISODE:-0}   # an empty-table episode: its frames give O_E (the robot alone)
CAMERA_KEY=${CAMERA_KEY:-}          # camera feature to augment (empty: the dataset's first camera)
SEED=${SEED:-0}                     # same seed, same placements, same bytes
SIM_DS=${SIM_DS:-}                  # a `build sim` dataset for part 2 (empty: build one)
WORK=${WORK:-outputs/examples/asor}
EPISODES=${EPISODES:-4}             # sim demos to build for part 2 when SIM_DS is empty
CAMERA=${CAMERA:-64x64}             # their camera (HxW)

# 1. Any dataset + cut-outs. O_E comes from the empty-table episode's frames (nearest state).
lerobot-lang augment asor-clutter --root "$DS" --out "$OUT" --sprites "$SPRITES" \
  --empty-episode "$EMPTY_EPISODE" ${CAMERA_KEY:+--camera "$CAMERA_KEY"} --seed "$SEED" --overwrite

# 2. A sim dataset needs no empty episode (O_E is re-rendered), and `--sprites sim` renders every
#    catalog object in each grid cell from the sim's segmentation instead of reading cut-outs.
if [[ -z $SIM_DS ]]; then
  SIM_DS=$WORK/sim_pick
  lerobot-lang build sim --task pick --episodes "$EPISODES" --camera-size "$CAMERA" --out "$SIM_DS" --overwrite
fi
SIM_OUT=$WORK/$(basename "$SIM_DS")_asor_sim
lerobot-lang augment asor-clutter --root "$SIM_DS" --out "$SIM_OUT" --sprites sim --seed "$SEED" --overwrite

echo "augmented: $OUT and $SIM_OUT (labels and placements in <dataset>/meta/lerobot_lang/asor.json)"
echo "train on them: lerobot-train --config_path configs/train/asor_ea_tabletop_pick.yaml --dataset.root=$SIM_OUT ..."
