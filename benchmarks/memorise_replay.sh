#!/usr/bin/env bash
# Issue 15, item 1: the memorise-and-replay proof. Every policy type (and LeRobot's ACT) is trained on
# the same DEMOS pick demos, then run closed loop on exactly those seeded scenes: the env replays each
# demo's scene from its expert seed (--env.scene_seeds, read from the dataset's sidecar), through
# `lerobot-lang bench lp` (its eval seeds 100000.. map to scene_seeds[0..DEMOS-1]). In a deterministic
# sim a correct imitation learner replays its own demos: goal >= 9 of 10 for every type, with
# <= MINUTES of one core of training each. Image policies train in their CPU presets
# (configs/train/<type>_tabletop_pick_cpu.yaml), frames through the decoded-frame cache.
#   OUT=outputs/memorise MINUTES=10 bash benchmarks/memorise_replay.sh
# Knobs: DEMOS (10), MINUTES (10 per type), SIDE (64: camera side), ARMS (default: all nine),
# EXTRA (more lerobot-train flags for every arm, e.g. EXTRA="--policy.optimizer_lr=0.001"),
# STORAGE (png: lossless frames, the default, as the env renders them; video: lerobot's AV1 videos),
# NOISE (0: clean demos; SIGMA: DART demos of the same kind, build sim --expert-noise SIGMA),
# DECAY_STEPS (per arm, "arm=N ...": --policy.scheduler_decay_steps=N for that arm, the VAE-GAN family's
# cosine learning-rate decay over the N steps its box is expected to hold; e.g. DECAY_STEPS="tfa=4000").
# One process at a time (OMP_NUM_THREADS=1). Writes $OUT/results.md and $OUT/results.json.
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=${MUJOCO_GL:-egl} OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} HF_HUB_OFFLINE=1
BIN=${BIN:-.venv/bin}
OUT=${OUT:-outputs/memorise}
DEMOS=${DEMOS:-10}; MINUTES=${MINUTES:-10}; SIDE=${SIDE:-64}; STORAGE=${STORAGE:-png}; NOISE=${NOISE:-0}
ARMS=${ARMS:-"languagepolicies fcvn_language fcvn_attention vaegan_mdn tfa rvlnbert asor_ia asor_ea act"}
DATA=$OUT/data/pick_${DEMOS}_${STORAGE}_noise$NOISE; ASOR=${DATA}_asor
mkdir -p "$OUT/logs"

[[ -d $DATA ]] || $BIN/lerobot-lang build sim --task pick --episodes "$DEMOS" --seed 0 --out "$DATA" --camera-size "${SIDE}x$SIDE" \
  --image-storage "$STORAGE" --expert-noise "$NOISE"
[[ -d $ASOR ]] || $BIN/lerobot-lang augment asor-clutter --root "$DATA" --out "$ASOR" --sprites sim --seed 0
SEEDS=$($BIN/python -c "import sys; from lerobot_lang.sidecar import read_episode_entries
print('[' + ','.join(str(e['info']['expert_seed']) for e in read_episode_entries(sys.argv[1])) + ']')" "$DATA")
echo "training scenes (expert seeds): $SEEDS" | tee "$OUT/logs/seeds.txt"

decay_flag() {  # arm -> its --policy.scheduler_decay_steps flag from DECAY_STEPS, or nothing
  local pair
  for pair in ${DECAY_STEPS:-}; do [[ ${pair%%=*} == "$1" ]] && echo "--policy.scheduler_decay_steps=${pair#*=}"; done
  return 0
}

train() {  # arm, dataset, lerobot-train flags...
  local arm=$1 data=$2; shift 2
  [[ -f $OUT/train/$arm/checkpoints/last/pretrained_model/config.json ]] && return 0
  rm -rf "$OUT/train/$arm"
  local decay; decay=$(decay_flag "$arm")
  # time-boxed: lerobot-train saves every 100 steps and is stopped after MINUTES; the last save is scored
  timeout $((MINUTES * 60)) $BIN/lerobot-train "$@" --dataset.repo_id="local/$(basename "$data")" --dataset.root="$data" \
    --dataset.video_backend=frame_cache --steps=1000000 --save_freq=100 --log_freq=50 --env_eval_freq=0 --seed=1000 \
    ${EXTRA:-} $decay --output_dir="$OUT/train/$arm" > "$OUT/logs/train_$arm.log" 2>&1 || true
}

for arm in $ARMS; do
  case $arm in
    languagepolicies) train "$arm" "$DATA" --config_path configs/train/lp_tabletop_pick.yaml ;;
    fcvn_language) train "$arm" "$DATA" --config_path configs/train/fcvn_tabletop_pick_cpu.yaml --policy.conditioning=language ;;
    fcvn_attention) train "$arm" "$DATA" --config_path configs/train/fcvn_tabletop_pick_cpu.yaml --policy.conditioning=attention ;;
    vaegan_mdn) train "$arm" "$DATA" --config_path configs/train/vaegan_mdn_tabletop_pick_cpu.yaml ;;
    tfa) train "$arm" "$DATA" --config_path configs/train/tfa_tabletop_pick_cpu.yaml ;;
    rvlnbert) train "$arm" "$DATA" --config_path configs/train/rvlnbert_tabletop_pick_cpu.yaml ;;
    asor_ia) train "$arm" "$ASOR" --config_path configs/train/asor_ia_tabletop_pick_cpu.yaml ;;
    asor_ea) train "$arm" "$ASOR" --config_path configs/train/asor_ea_tabletop_pick_cpu.yaml ;;
    act) train "$arm" "$DATA" --policy.type=act --policy.pretrained_backbone_weights=null --policy.device=cpu \
      --policy.push_to_hub=false --batch_size=8 --num_workers=0 ;;
    *) echo "unknown arm $arm" >&2; exit 2 ;;
  esac
  [[ -f $OUT/bench/$arm/results.json ]] && continue
  $BIN/lerobot-lang bench lp --policy "$OUT/train/$arm/checkpoints/last/pretrained_model" --out "$OUT/bench/$arm" \
    --task pick --protocols benign --episodes "$DEMOS" --batch-size 1 --policy-arg=--env.scene_seeds="$SEEDS" \
    --policy-arg=--env.observation_height="$SIDE" --policy-arg=--env.observation_width="$SIDE" > "$OUT/logs/bench_$arm.log" 2>&1
done
$BIN/python - "$OUT" $ARMS <<'PY'
import json, pathlib, re, sys
out, arms = pathlib.Path(sys.argv[1]), sys.argv[2:]
rows, lines = {}, ["| type | replayed (of demos) | Pick | Dtc | steps trained |", "|---|---:|---:|---:|---:|"]
for arm in arms:
    t = json.loads((out / "bench" / arm / "results.json").read_text())["protocols"]["benign"]
    state = out / "train" / arm / "checkpoints" / "last" / "training_state" / "training_step.json"
    steps = json.loads(state.read_text())["step"] if state.is_file() else None
    rows[arm] = {"success": t["success"], "Pick": t.get("Pick"), "Dtc": t.get("Dtc"), "episodes": t["episodes"], "steps": steps}
    replayed = round(t["success"] * t["episodes"])
    lines.append(f"| {arm} | {replayed} / {t['episodes']} | {t.get('Pick', 0):.2f} | {t.get('Dtc', 0):.2f} | {steps} |")
(out / "results.json").write_text(json.dumps(rows, indent=1))
(out / "results.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
PY
