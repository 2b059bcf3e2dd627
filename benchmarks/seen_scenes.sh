#!/usr/bin/env bash
# Issue 15, item 6's measured reason: the same checkpoint on N of its own training scenes (the demos'
# expert seeds, read from the dataset's sidecar, through --env.scene_seeds) against the unseen scenes
# three_arms.sh scored. High seen / low unseen: a generalisation gap; low on both: under-fitting.
#   CKPT=outputs/three_arms_tfa_mean/train/a_bc/checkpoints/last/pretrained_model \
#   DATA=outputs/three_arms_tfa_mean/data/pick_350 OUT=outputs/seen_tfa N=50 bash benchmarks/seen_scenes.sh
# Knobs: CKPT, DATA (the plain build the checkpoint's data came from), OUT, N (50), SIDE (64).
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=${MUJOCO_GL:-egl} OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} HF_HUB_OFFLINE=1
BIN=${BIN:-.venv/bin}; N=${N:-50}; SIDE=${SIDE:-64}
: "${CKPT:?CKPT=<pretrained_model dir>}" "${DATA:?DATA=<the training build>}" "${OUT:?OUT=<output dir>}"
SEEDS=$($BIN/python -c "import sys; from lerobot_lang.sidecar import read_episode_entries
seeds = [e['info']['expert_seed'] for e in read_episode_entries(sys.argv[1])][: int(sys.argv[2])]
print('[' + ','.join(map(str, seeds)) + ']')" "$DATA" "$N")
mkdir -p "$OUT"
echo "seen scenes (expert seeds of $DATA's first $N episodes): $SEEDS" | tee "$OUT/seeds.txt"
$BIN/lerobot-lang bench lp --policy "$CKPT" --out "$OUT/bench" --task pick --protocols benign --episodes "$N" \
  --batch-size 1 --policy-arg=--env.scene_seeds="$SEEDS" --policy-arg=--env.observation_height="$SIDE" \
  --policy-arg=--env.observation_width="$SIDE"
$BIN/python -c "import json,sys; b = json.load(open(sys.argv[1]))['protocols']['benign']
print(f\"seen scenes: Pick {b['Pick']:.2f}  Dtc {b['Dtc']:.2f}  ({sys.argv[2]} episodes)\")" "$OUT/bench/results.json" "$N"
