#!/usr/bin/env bash
# Issue 13's "do not get worse" check: every policy type trained briefly on the same small sim pick
# set, then `lerobot-lang bench lp` on the same 10 unseen scenes (benign). Run it once on the code
# before a change and once after, from each checkout's root (same seeds, same budgets):
#   OUT=outputs/ten_scene/before bash benchmarks/ten_scene_bench.sh
# Budget knobs: EPISODES (40 demos), LP_STEPS (300, batch 64), STEPS (100, batch 8 for the image
# policies), SCENES (10), ARMS (default: all). One process at a time (OMP_NUM_THREADS=1).
set -euo pipefail
export MUJOCO_GL=${MUJOCO_GL:-egl} OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} HF_HUB_OFFLINE=1
OUT=${OUT:?set OUT to the results folder}
EPISODES=${EPISODES:-40}; LP_STEPS=${LP_STEPS:-300}; STEPS=${STEPS:-100}; SCENES=${SCENES:-10}
ARMS=${ARMS:-"languagepolicies fcvn_language fcvn_attention vaegan_mdn tfa rvlnbert asor_ia asor_ea"}
DATA=$OUT/data/pick_64; ASOR=$OUT/data/pick_64_asor
mkdir -p "$OUT/logs"

[[ -d $DATA ]] || lerobot-lang build sim --task pick --episodes "$EPISODES" --seed 0 --out "$DATA" --camera-size 64x64
[[ -d $ASOR ]] || lerobot-lang augment asor --root "$DATA" --out "$ASOR" --sprites sim --seed 0

train() {  # arm, config, dataset, steps, batch, extra flags...
  local arm=$1 config=$2 data=$3 steps=$4 batch=$5; shift 5
  [[ -f $OUT/train/$arm/checkpoints/last/pretrained_model/config.json ]] && return 0
  rm -rf "$OUT/train/$arm"
  local started=$SECONDS
  lerobot-train --config_path "configs/train/$config" --dataset.repo_id="local/$(basename "$data")" \
    --dataset.root="$data" --steps="$steps" --batch_size="$batch" --save_freq="$steps" --log_freq=50 \
    --env_eval_freq=1000000 --seed=1000 --output_dir="$OUT/train/$arm" "$@" > "$OUT/logs/train_$arm.log" 2>&1
  echo "$arm trained in $((SECONDS - started)) s" | tee -a "$OUT/logs/times.txt"
}

for arm in $ARMS; do
  case $arm in
    languagepolicies) train "$arm" lp_tabletop_pick.yaml "$DATA" "$LP_STEPS" 64 ;;
    fcvn_language) train "$arm" fcvn_tabletop_pick.yaml "$DATA" "$STEPS" 8 --policy.conditioning=language --policy.image_size=64 ;;
    fcvn_attention) train "$arm" fcvn_tabletop_pick.yaml "$DATA" "$STEPS" 8 --policy.conditioning=attention --policy.image_size=64 ;;
    vaegan_mdn) train "$arm" vaegan_mdn_tabletop_pick.yaml "$DATA" "$STEPS" 8 ;;
    tfa) train "$arm" tfa_tabletop_pick.yaml "$DATA" "$STEPS" 8 ;;
    rvlnbert) train "$arm" rvlnbert_tabletop_pick.yaml "$DATA" "$STEPS" 8 ;;
    asor_ia) train "$arm" asor_ia_tabletop_pick.yaml "$ASOR" "$STEPS" 8 ;;
    asor_ea) train "$arm" asor_ea_tabletop_pick.yaml "$ASOR" "$STEPS" 8 ;;
    *) echo "unknown arm $arm" >&2; exit 2 ;;
  esac
  [[ -f $OUT/bench/$arm/results.json ]] && continue
  started=$SECONDS
  lerobot-lang bench lp --policy "$OUT/train/$arm/checkpoints/last/pretrained_model" --out "$OUT/bench/$arm" \
    --task pick --protocols benign --episodes "$SCENES" --batch-size 1 \
    --policy-arg=--env.observation_height=64 --policy-arg=--env.observation_width=64 > "$OUT/logs/bench_$arm.log" 2>&1
  echo "$arm benched in $((SECONDS - started)) s" | tee -a "$OUT/logs/times.txt"
done
python - "$OUT" $ARMS <<'PY'
import json, sys
out, arms = sys.argv[1], sys.argv[2:]
print("| arm | success | Pick | Dtc | nDTW | SDTW | Dst (cm) | episodes |")
print("|---|---:|---:|---:|---:|---:|---:|---:|")
for arm in arms:
    t = json.load(open(f"{out}/bench/{arm}/results.json"))["protocols"]["benign"]
    f = lambda k: "—" if t.get(k) is None else f"{t[k]:.3f}"
    print(f"| {arm} | {f('success')} | {f('Pick')} | {f('Dtc')} | {f('nDTW')} | {f('SDTW')} | {f('Dst')} | {t['episodes']} |")
PY
