#!/usr/bin/env bash
# Issue 15: the recurrent types' checkpoints of a memorise run (benchmarks/memorise_replay.sh) replayed
# on their demos' own scenes twice, with the recurrence carried over the episode (the papers') and with
# the training window rerun every step (--policy.inference_memory=window, ours): same weights, so any
# difference is the inference alone.
#   SRC=outputs/memorise_rows bash benchmarks/memorise_inference_memory.sh
# Writes $SRC/bench_memory/<arm>_<mode>/ and prints one line per arm and mode.
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=${MUJOCO_GL:-egl} OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} HF_HUB_OFFLINE=1
BIN=${BIN:-.venv/bin}
SRC=${SRC:-outputs/memorise_rows}; SIDE=${SIDE:-64}; DEMOS=${DEMOS:-10}
ARMS=${ARMS:-"rvlnbert vaegan_mdn tfa asor_ia asor_ea"}; MODES=${MODES:-"carry window"}
SEEDS=$(sed 's/.*: //' "$SRC/logs/seeds.txt")
for arm in $ARMS; do
  for mode in $MODES; do
    out=$SRC/bench_memory/${arm}_$mode
    [[ -f $out/results.json ]] || $BIN/lerobot-lang bench lp --policy "$SRC/train/$arm/checkpoints/last/pretrained_model" \
      --out "$out" --task pick --protocols benign --episodes "$DEMOS" --batch-size 1 --policy-arg=--env.scene_seeds="$SEEDS" \
      --policy-arg=--env.observation_height="$SIDE" --policy-arg=--env.observation_width="$SIDE" \
      --policy-arg=--policy.inference_memory=$mode > "$out.log" 2>&1
    $BIN/python -c "import json, sys; t = json.load(open(sys.argv[1]))['protocols']['benign']
print(f\"{sys.argv[2]:<12} {sys.argv[3]:<7} replayed {round(t['success'] * t['episodes'])} / {t['episodes']}  Dtc {t.get('Dtc', 0):.2f}\")" \
      "$out/results.json" "$arm" "$mode"
  done
done
