#!/usr/bin/env bash
# Issue 15, item 6: behaviour cloning vs DART vs DART + DAgger for one reactive type, same CPU budget
# per arm, scored on EVAL unseen pick scenes (`lerobot-lang bench lp`'s benign protocol: eval seeds
# 100000.., never a build seed).
#   (a) plain BC: DEMOS clean expert demos, MINUTES of training
#   (b) DART: DEMOS demos built with --expert-noise NOISE (clean labels), MINUTES of training
#   (c) DART + DAgger: (b)'s data, 2/3 of MINUTES of training, then `lerobot-lang dagger` ROUNDS rounds of
#       ROLLOUTS rollouts each (beta 0.5, halved per round), the round's training steps sized so the whole
#       arm (training, rollouts, labelling, fine-tuning) fits the remaining third; its wall time is printed.
#   OUT=outputs/three_arms TYPE=fcvn_language MINUTES=15 bash benchmarks/three_arms.sh
# The ASOR types train on each dataset's `augment asor-clutter --sprites sim` copy, and their DAgger
# rounds on the aggregate's copy (`dagger --augment asor`).
# Also scored: c_base, arm (c)'s start alone (what the DAgger rounds added to it).
# Knobs: TYPE (fcvn_language | fcvn_attention | vaegan_mdn | tfa | rvlnbert | asor_ia | asor_ea | act), DEMOS (350), MINUTES (15),
# EVAL (100), NOISE (0.02), ROUNDS (2), ROLLOUTS (20), SIDE (64), ROUND_MIN (minutes a DAgger round spends
# outside training: rollouts, labelling, writing and merging the round's episodes; default 1 + DEMOS / 250,
# since the merge copies the whole dataset: a round on 2,000 demos took ~10 min on 2026-12-24). Arms (a) and (b) train side by side
# (one core each, OMP_NUM_THREADS=1). Writes $OUT/results.{md,json} and $OUT/curves.png (training loss).
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=${MUJOCO_GL:-egl} OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} HF_HUB_OFFLINE=1
BIN=${BIN:-.venv/bin}
OUT=${OUT:-outputs/three_arms}; TYPE=${TYPE:-fcvn_language}
DEMOS=${DEMOS:-350}; MINUTES=${MINUTES:-15}; EVAL=${EVAL:-100}; NOISE=${NOISE:-0.02}
ROUNDS=${ROUNDS:-2}; ROLLOUTS=${ROLLOUTS:-20}; SIDE=${SIDE:-64}; ROUND_MIN=${ROUND_MIN:-$((1 + DEMOS / 250))}
CLEAN=$OUT/data/pick_$DEMOS; DART=$OUT/data/pick_${DEMOS}_dart$NOISE
mkdir -p "$OUT/logs"

case $TYPE in
  fcvn_language) FLAGS=(--config_path configs/train/fcvn_tabletop_pick_cpu.yaml --policy.conditioning=language) ;;
  fcvn_attention) FLAGS=(--config_path configs/train/fcvn_tabletop_pick_cpu.yaml --policy.conditioning=attention) ;;
  vaegan_mdn|tfa|rvlnbert|asor_ia|asor_ea) FLAGS=(--config_path "configs/train/${TYPE}_tabletop_pick_cpu.yaml") ;;
  # LeRobot's ACT, the reference: ResNet-18 from scratch (no hub weights), as in memorise_replay.sh
  act) FLAGS=(--policy.type=act --policy.pretrained_backbone_weights=null --policy.device=cpu --policy.push_to_hub=false
              --batch_size=8 --num_workers=0) ;;
  *) echo "TYPE $TYPE: one of fcvn_language fcvn_attention vaegan_mdn tfa rvlnbert asor_ia asor_ea act" >&2; exit 2 ;;
esac
AUGMENT=none; [[ $TYPE == asor_* ]] && AUGMENT=asor
SAVE_EVERY=200; [[ $TYPE == act ]] && SAVE_EVERY=25  # ACT takes ~2.4 s a step on one core: a save inside each box

CONFIG=$(printf '%s\n' "${FLAGS[@]}" | grep -m1 '\.yaml$' || true)
# DAgger's fine-tuning keeps the preset's batch
if [[ -n $CONFIG ]]; then BATCH=$(grep -oP '^batch_size:\s*\K\d+' "$CONFIG"); else BATCH=8; fi

build() {  # out, noise; then its ASOR copy out_asor for the ASOR types
  [[ -f $1/meta/info.json ]] || $BIN/lerobot-lang build sim --task pick --episodes "$DEMOS" --seed 0 --out "$1" \
    --camera-size "${SIDE}x$SIDE" --image-storage png --expert-noise "$2" > "$OUT/logs/build_$(basename "$1").log" 2>&1
  [[ $AUGMENT == none || -f ${1}_asor/meta/info.json ]] || $BIN/lerobot-lang augment asor-clutter --root "$1" \
    --out "${1}_asor" --sprites sim --seed 0 > "$OUT/logs/augment_$(basename "$1").log" 2>&1
}
trained_on() { if [[ $AUGMENT == asor ]]; then echo "${1}_asor"; else echo "$1"; fi; }  # plain build -> training data
train() {  # arm, dataset, minutes
  local arm=$1 data=$2 minutes=$3
  [[ -f $OUT/train/$arm/checkpoints/last/pretrained_model/config.json ]] && return 0
  rm -rf "$OUT/train/$arm"
  timeout $((minutes * 60)) $BIN/lerobot-train "${FLAGS[@]}" --dataset.repo_id="local/$(basename "$data")" \
    --dataset.root="$data" --dataset.video_backend=frame_cache --steps=1000000 --save_freq=$SAVE_EVERY --log_freq=10 \
    --env_eval_freq=0 --seed=1000 --output_dir="$OUT/train/$arm" > "$OUT/logs/train_$arm.log" 2>&1 || true
}
score() {  # arm, checkpoint
  [[ -f $OUT/bench/$1/results.json ]] || $BIN/lerobot-lang bench lp --policy "$2" --out "$OUT/bench/$1" --task pick \
    --protocols benign --episodes "$EVAL" --batch-size 1 --policy-arg=--env.observation_height="$SIDE" \
    --policy-arg=--env.observation_width="$SIDE" > "$OUT/logs/bench_$1.log" 2>&1
}
last_step() { $BIN/python -c "import json,sys; print(json.load(open(sys.argv[1]))['step'])" \
  "$OUT/train/$1/checkpoints/last/training_state/training_step.json"; }

build "$CLEAN" 0 & build "$DART" "$NOISE"; wait
train a_bc "$(trained_on "$CLEAN")" "$MINUTES" & train b_dart "$(trained_on "$DART")" "$MINUTES"; wait
(score a_bc "$OUT/train/a_bc/checkpoints/last/pretrained_model"
 score b_dart "$OUT/train/b_dart/checkpoints/last/pretrained_model") &  # on the other core, one after the other
BASE=$((MINUTES * 2 / 3)); START=$(date +%s)
train c_base "$(trained_on "$DART")" "$BASE"
# the rest of the budget, less ROUND_MIN per round outside training, goes to the rounds' fine-tuning
PER_MIN=$(( $(last_step c_base) / BASE )); LEFT=$(( (MINUTES - BASE) * 60 - ROUNDS * ROUND_MIN * 60 ))
STEPS=$(( PER_MIN * LEFT / 60 / ROUNDS )); (( STEPS >= 10 )) || STEPS=10  # a slow type (ACT) keeps to its budget
echo "c: base $(last_step c_base) steps in $BASE min; DAgger $ROUNDS x $ROLLOUTS rollouts, $STEPS steps a round"
$BIN/lerobot-lang dagger --policy "$OUT/train/c_base/checkpoints/last/pretrained_model" --root "$DART" \
  --out "$OUT/data/pick_dagger" --rounds "$ROUNDS" --episodes "$ROLLOUTS" --steps "$STEPS" --eval-episodes 0 --augment "$AUGMENT" \
  --train-arg=--dataset.video_backend=frame_cache --train-arg=--batch_size="$BATCH" --train-arg=--save_freq=1000000 > "$OUT/logs/dagger.log" 2>&1
echo "c: whole arm $(( ($(date +%s) - START) / 60 )) min of one core (budget $MINUTES)" | tee "$OUT/logs/c_budget.txt"
wait
score c_base "$OUT/train/c_base/checkpoints/last/pretrained_model" &  # (c)'s start alone: what the DAgger rounds added
score c_dagger "$OUT/data/pick_dagger.dagger/round_$ROUNDS/train/checkpoints/last/pretrained_model"
wait

$BIN/python benchmarks/three_arms_report.py "$OUT" "$TYPE"  # results.{md,json}, curves.png
