#!/usr/bin/env bash
# Issue 18's results in one run: the detector trained on sim renders, its accuracy on unseen scenes
# (benign and illumination), its latency, and LanguagePolicies from pixels against LP from the oracle
# (the same checkpoint, the same scenes).
#   OUT=outputs/detector bash benchmarks/detector_run.sh
# Knobs: EPISODES (200 demos at 128², the training frames), TASK (pick_pour: the demos' task), STRIDE
# (4: every k-th frame of an episode is a training frame), MINUTES (20: the detector's
# training budget, one core), STEPS (20000, a cap), SCENES (1000 per protocol), EVAL (100 LP episodes per
# protocol), LP (the shipped pick_pour checkpoint), WORKERS (2, the build), LR (2e-3), INIT (a detector to
# start from: a second stage of an earlier run, e.g. INIT=outputs/detector/model LR=1e-3), DATA (the
# training set; default $OUT/data/${TASK}_${EPISODES}_128, built when missing).
# Writes $OUT/train.txt, $OUT/eval/report.{md,json}, $OUT/lp_oracle/ and $OUT/lp_pixels/ (bench lp results).
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=${MUJOCO_GL:-egl} OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} HF_HUB_OFFLINE=1
BIN=${BIN:-.venv/bin}
OUT=${OUT:-outputs/detector}; EPISODES=${EPISODES:-200}; MINUTES=${MINUTES:-20}; STEPS=${STEPS:-20000}
SCENES=${SCENES:-1000}; EVAL=${EVAL:-100}; WORKERS=${WORKERS:-2}; LR=${LR:-2e-3}; INIT=${INIT:-}
TASK=${TASK:-pick_pour}; STRIDE=${STRIDE:-4}
LP=${LP:-lerobot_lang/checkpoints/lp_pick_pour}
DATA=${DATA:-$OUT/data/${TASK}_${EPISODES}_128}
mkdir -p "$OUT/logs"
[[ -f $DATA/meta/info.json ]] || $BIN/lerobot-lang build sim --task "$TASK" --episodes "$EPISODES" --seed 0 --out "$DATA" \
  --camera-size 128x128 --workers "$WORKERS" > "$OUT/logs/build.log" 2>&1
[[ -f $OUT/model/model.safetensors ]] || $BIN/lerobot-lang detect train --root "$DATA" --out "$OUT/model" --steps "$STEPS" \
  --minutes "$MINUTES" --lr "$LR" --frame-stride "$STRIDE" ${INIT:+--init "$INIT"} 2> "$OUT/logs/train.log" | tee "$OUT/train.txt"
[[ -f $OUT/eval/report.json ]] || $BIN/lerobot-lang detect eval --model "$OUT/model" --out "$OUT/eval" --scenes "$SCENES" \
  --protocols benign,illumination 2> "$OUT/logs/eval.log"
cat "$OUT/eval/report.md"
for source in oracle pixels; do
  extra=(); [[ $source == pixels ]] && extra=(--policy-arg=--env.detector="$OUT/model")
  [[ -f $OUT/lp_$source/results.json ]] || $BIN/lerobot-lang bench lp --policy "$LP" --out "$OUT/lp_$source" \
    --task pick_pour --protocols benign,illumination --episodes "$EVAL" --subtask-commands "${extra[@]}" \
    > "$OUT/logs/lp_$source.log" 2>&1
  if [[ -f $OUT/logs/lp_$source.log ]]; then tail -3 "$OUT/logs/lp_$source.log" | head -2; fi  # none when linked from elsewhere
done
