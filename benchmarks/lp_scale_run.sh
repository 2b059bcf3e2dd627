#!/usr/bin/env bash
# Issue 14's LanguagePolicies run: data, then two trainings side by side (LP's scalar class id vs the
# one-hot id encoding, one core each, same data, seed and budget), then the same unseen scenes for both.
#   EPISODES=1200 MINUTES=55 SCENES=100 TBS=512 bash benchmarks/lp_scale_run.sh    (the 2.4 k run of 2026-12-18)
#   EPISODES=2500 CAMERAS=none ENCODINGS=onehot TBS=128 MINUTES=50 bash benchmarks/lp_scale_run.sh
# Writes data/pp$EPISODES, outputs/train/lp_pp${EPISODES}_$ENC, outputs/bench/lp_pp${EPISODES}_$ENC for each
# ENC of $ENCODINGS (default: both); the build's wall time goes to logs/build_pp$EPISODES.log.
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1
EPISODES=${EPISODES:-1200}; MINUTES=${MINUTES:-55}; SCENES=${SCENES:-100}
CAMERAS=${CAMERAS:-top}; ENCODINGS=${ENCODINGS:-scalar onehot}; TBS=${TBS:-128}; SAVE=${SAVE:-250}
BIN=.venv/bin
DATA=data/pp$EPISODES
if [ ! -d "$DATA" ]; then
  start=$(date +%s)
  $BIN/lerobot-lang build sim --task pick_pour --episodes "$EPISODES" --seed 0 --out "$DATA" --workers 2 \
    --cameras "$CAMERAS" > logs/build_pp$EPISODES.log 2>&1
  echo "build: $EPISODES scenes in $(( $(date +%s) - start )) s (--cameras $CAMERAS, 2 workers)" | tee -a logs/build_pp$EPISODES.log
fi
for enc in $ENCODINGS; do
  timeout $((MINUTES * 60)) $BIN/lerobot-train --config_path configs/train/lp_tabletop_pick_pour_fast.yaml \
    --dataset.repo_id=local/pp$EPISODES --dataset.root=$DATA --policy.object_encoding=$enc --policy.trajectory_batch_size=$TBS --save_freq=$SAVE \
    --output_dir=outputs/train/lp_pp${EPISODES}_$enc > logs/train_lp_pp${EPISODES}_$enc.log 2>&1 || true &
done
wait
for enc in $ENCODINGS; do
  $BIN/lerobot-lang bench lp --policy outputs/train/lp_pp${EPISODES}_$enc/checkpoints/last/pretrained_model \
    --out outputs/bench/lp_pp${EPISODES}_$enc --task pick_pour --subtask-commands --episodes "$SCENES" \
    --protocols benign --batch-size 2 > logs/bench_lp_pp${EPISODES}_$enc.log 2>&1 &
done
wait
