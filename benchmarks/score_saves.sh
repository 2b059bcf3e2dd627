#!/usr/bin/env bash
# Issue 15, item 1: score several saves of one memorise arm on its own demo scenes, not the last one
# alone. A 10-scene replay count of a single checkpoint moves by several scenes from one save to the
# next (RESULTS.md, "motor_latent"), so a recipe is compared on the mean over its last saves.
#   OUT=outputs/mem_vae_mean ARM=vaegan_mdn STEPS="3000 3500 4000 4500 5000" bash benchmarks/score_saves.sh
# OUT and ARM as given to benchmarks/memorise_replay.sh (its $OUT/train/$ARM/checkpoints/<step> saves and
# its seeds file $OUT/logs/seeds.txt); DEMOS (10) and SIDE (64) as there. One process (OMP_NUM_THREADS=1).
# Writes $OUT/saves_$ARM.md and $OUT/saves_$ARM.json.
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=${MUJOCO_GL:-egl} OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} HF_HUB_OFFLINE=1
BIN=${BIN:-.venv/bin}
: "${OUT:?set OUT}" "${ARM:?set ARM}" "${STEPS:?set STEPS}"
DEMOS=${DEMOS:-10}; SIDE=${SIDE:-64}
SEEDS=$(sed -n 's/^training scenes (expert seeds): //p' "$OUT/logs/seeds.txt")
for step in $STEPS; do
  name=$(printf "%07d" "$step")
  ckpt=$OUT/train/$ARM/checkpoints/$name/pretrained_model
  [[ -d $ckpt ]] || { echo "no save $ckpt" >&2; exit 2; }
  [[ -f $OUT/bench/${ARM}_saves/$name/results.json ]] && continue
  $BIN/lerobot-lang bench lp --policy "$ckpt" --out "$OUT/bench/${ARM}_saves/$name" --task pick --protocols benign \
    --episodes "$DEMOS" --batch-size 1 --policy-arg=--env.scene_seeds="$SEEDS" \
    --policy-arg=--env.observation_height="$SIDE" --policy-arg=--env.observation_width="$SIDE" \
    > "$OUT/logs/bench_${ARM}_save$name.log" 2>&1
done
$BIN/python - "$OUT" "$ARM" $STEPS <<'PY'
import json, pathlib, sys
out, arm, steps = pathlib.Path(sys.argv[1]), sys.argv[2], [int(s) for s in sys.argv[3:]]
rows = {}
for step in steps:
    t = json.loads((out / "bench" / f"{arm}_saves" / f"{step:07d}" / "results.json").read_text())["protocols"]["benign"]
    rows[step] = {"replayed": round(t["success"] * t["episodes"]), "episodes": t["episodes"], "Dtc": t.get("Dtc")}
mean = sum(r["replayed"] for r in rows.values()) / len(rows)
lines = [f"| {arm} save | " + " | ".join(str(s) for s in steps) + " | mean |", "|---|" + "---:|" * (len(steps) + 1),
         "| replayed | " + " | ".join(f"{r['replayed']} / {r['episodes']}" for r in rows.values()) + f" | {mean:.1f} |",
         "| Dtc | " + " | ".join(f"{r['Dtc']:.2f}" for r in rows.values()) + " | |"]
(out / f"saves_{arm}.json").write_text(json.dumps({"saves": rows, "mean_replayed": mean}, indent=1))
(out / f"saves_{arm}.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
PY
