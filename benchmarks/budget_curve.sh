#!/usr/bin/env bash
# Issue 15, item 6's measured reason: does a reactive type fit its 350 training demos within the
# issue's budget? One behaviour-cloning run of MINUTES (default 45: a type's whole three-arm budget)
# on one core, then its saves nearest to each third of the run scored on SEEN of its own training
# scenes (the demos' expert seeds, --env.scene_seeds) and on EVAL unseen scenes (eval seeds 100000..,
# as three_arms.sh). Seen low: the budget under-fits; seen high and unseen low: a generalisation gap.
#   OUT=outputs/budget_fcvn_att TYPE=fcvn_attention DATA=outputs/three_arms_asor_ia/data/pick_350_dart0.02 bash benchmarks/budget_curve.sh
# Knobs: TYPE (fcvn_language | fcvn_attention | vaegan_mdn | tfa | rvlnbert | asor_ia | asor_ea), DATA (a
# `build sim --task pick --image-storage png` set; the ASOR types train on its _asor copy, which must
# exist), MINUTES (45), SEEN (50), EVAL (100), SIDE (64), SAVE_EVERY (1000 steps).
# Writes $OUT/curve.md and $OUT/curve.json.
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=${MUJOCO_GL:-egl} OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} HF_HUB_OFFLINE=1
BIN=${BIN:-.venv/bin}
: "${OUT:?set OUT}" "${TYPE:?set TYPE}" "${DATA:?set DATA}"
MINUTES=${MINUTES:-45}; SEEN=${SEEN:-50}; EVAL=${EVAL:-100}; SIDE=${SIDE:-64}; SAVE_EVERY=${SAVE_EVERY:-1000}
case $TYPE in
  fcvn_language|fcvn_attention) FLAGS=(--config_path configs/train/fcvn_tabletop_pick_cpu.yaml --policy.conditioning="${TYPE#fcvn_}") ;;
  vaegan_mdn|tfa|rvlnbert|asor_ia|asor_ea) FLAGS=(--config_path "configs/train/${TYPE}_tabletop_pick_cpu.yaml") ;;
  *) echo "TYPE $TYPE: one of fcvn_language fcvn_attention vaegan_mdn tfa rvlnbert asor_ia asor_ea" >&2; exit 2 ;;
esac
TRAIN_DATA=$DATA; [[ $TYPE == asor_* ]] && TRAIN_DATA=${DATA}_asor
mkdir -p "$OUT/logs"
SEEDS=$($BIN/python -c "import sys; from lerobot_lang.sidecar import read_episode_entries
seeds = [e['info']['expert_seed'] for e in read_episode_entries(sys.argv[1])][: int(sys.argv[2])]
print('[' + ','.join(map(str, seeds)) + ']')" "$DATA" "$SEEN")

if [[ ! -f $OUT/train/checkpoints/last/pretrained_model/config.json ]]; then
  rm -rf "$OUT/train"
  timeout $((MINUTES * 60)) $BIN/lerobot-train "${FLAGS[@]}" --dataset.repo_id="local/$(basename "$TRAIN_DATA")" \
    --dataset.root="$TRAIN_DATA" --dataset.video_backend=frame_cache --steps=10000000 --save_freq="$SAVE_EVERY" \
    --log_freq=50 --env_eval_freq=0 --seed=1000 --output_dir="$OUT/train" > "$OUT/logs/train.log" 2>&1 || true
fi
SAVES=($(ls "$OUT/train/checkpoints" | grep -E '^[0-9]+$' | sort -n))
N=${#SAVES[@]}; (( N >= 1 )) || { echo "no save in $OUT/train/checkpoints" >&2; exit 1; }
PICK=$(printf '%s\n' "${SAVES[$(( (N - 1) / 3 ))]}" "${SAVES[$(( 2 * (N - 1) / 3 ))]}" "${SAVES[$(( N - 1 ))]}" | uniq)
for save in $PICK; do
  ckpt=$OUT/train/checkpoints/$save/pretrained_model
  for where in seen unseen; do
    [[ -f $OUT/bench/$save/$where/results.json ]] && continue
    if [[ $where == seen ]]; then extra=(--episodes "$SEEN" --policy-arg=--env.scene_seeds="$SEEDS"); else extra=(--episodes "$EVAL"); fi
    $BIN/lerobot-lang bench lp --policy "$ckpt" --out "$OUT/bench/$save/$where" --task pick --protocols benign \
      --batch-size 1 "${extra[@]}" --policy-arg=--env.observation_height="$SIDE" \
      --policy-arg=--env.observation_width="$SIDE" > "$OUT/logs/bench_${save}_$where.log" 2>&1
  done
done
$BIN/python - "$OUT" "$TYPE" "$MINUTES" $PICK <<'PY'
import json, pathlib, re, sys
out, kind, minutes, saves = pathlib.Path(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4:]
log = (out / "logs" / "train.log").read_text()
rows = []
for save in saves:
    row = {"step": int(save)}
    for where in ("seen", "unseen"):
        b = json.loads((out / "bench" / save / where / "results.json").read_text())["protocols"]["benign"]
        row[where] = {"Pick": b["Pick"], "Dtc": b["Dtc"]}
    rows.append(row)
(out / "curve.json").write_text(json.dumps({"type": kind, "minutes": int(minutes), "rows": rows}, indent=1))
lines = [f"| {kind}, BC, {minutes} min of one core: step | Pick seen | Dtc seen | Pick unseen | Dtc unseen |",
         "|---:|---:|---:|---:|---:|"]
lines += [f"| {r['step']:,} | {r['seen']['Pick']:.2f} | {r['seen']['Dtc']:.2f} | {r['unseen']['Pick']:.2f} | {r['unseen']['Dtc']:.2f} |"
          for r in rows]
(out / "curve.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
PY
