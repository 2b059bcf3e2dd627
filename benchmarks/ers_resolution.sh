#!/usr/bin/env bash
# Issue 16, the ERS row: does the brute force's angular resolution bound the estimator's ARE?
# ERS is CDGT(p, scene) / max CDGT(p, {}): with the seed's pi/4 rings (8 azimuths, 17 approaches) a label
# moves in steps of 1/16, and which approach an obstacle blocks is geometry the five features do not
# see. Labels the same TRAIN training scenes (seeds 0..) and TEST test scenes (seeds 100000.., 3 per
# obstacle count) with AZIMUTHS approaches per ring, trains the shipped estimator (TREES trees, leaf LEAF)
# on them and evaluates it; BASE (a generation folder of the same seeds at 8 azimuths) gets the same
# training and evaluation on its first TRAIN scenes, for the comparison in one run.
#   OUT=outputs/ers_az16 AZIMUTHS=16 BASE=outputs/ers_ring bash benchmarks/ers_resolution.sh
# Writes $OUT/eval/table.md, $OUT/base_eval/table.md and $OUT/summary.txt. Resumable (ers generate labels
# only the missing scenes).
set -euo pipefail
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} MUJOCO_GL=${MUJOCO_GL:-egl}
BIN=${BIN:-.venv/bin}
OUT=${OUT:-outputs/ers_az16}; AZIMUTHS=${AZIMUTHS:-16}; BASE=${BASE:-outputs/ers_ring}
TRAIN=${TRAIN:-100}; TEST=${TEST:-27}; WORKERS=${WORKERS:-1}; LEAF=${LEAF:-20}; TREES=${TREES:-25}
mkdir -p "$OUT"
CACHE=$OUT/cache
$BIN/lerobot-lang ers generate --out "$OUT/train" --scenes "$TRAIN" --seed 0 --azimuths "$AZIMUTHS" --workers "$WORKERS" --cache "$CACHE"
$BIN/lerobot-lang ers generate --out "$OUT/test" --scenes "$TEST" --seed 100000 --azimuths "$AZIMUTHS" --workers "$WORKERS" --cache "$CACHE"
$BIN/lerobot-lang ers train --data "$OUT/train" --min-samples-leaf "$LEAF" --trees "$TREES" --out "$OUT/model.skops"
$BIN/lerobot-lang ers evaluate --data "$OUT/test" --model "$OUT/model.skops" --out "$OUT/eval"
# the base labels: the first TRAIN training scenes of BASE (linked), the same estimator recipe
rm -rf "$OUT/base_train"; mkdir -p "$OUT/base_train/scenes"
cp "$BASE/train/generation.json" "$OUT/base_train/"
for i in $(seq 0 $((TRAIN - 1))); do
  f=$(printf 'scene_%05d.npz' "$i"); ln -s "$(realpath "$BASE/train/scenes/$f")" "$OUT/base_train/scenes/$f"
done
$BIN/lerobot-lang ers train --data "$OUT/base_train" --min-samples-leaf "$LEAF" --trees "$TREES" --out "$OUT/base_model.skops"
$BIN/lerobot-lang ers evaluate --data "$BASE/test" --model "$OUT/base_model.skops" --out "$OUT/base_eval"
$BIN/python - "$OUT" "$AZIMUTHS" <<'PY' | tee "$OUT/summary.txt"
import json, sys
out, az = sys.argv[1], sys.argv[2]
for name, label in (("base_eval", "8 azimuths (17 approaches)"), ("eval", f"{az} azimuths ({2 * int(az) + 1} approaches)")):
    s = json.load(open(f"{out}/{name}/report.json"))["summary"]
    by = " ".join(f"{row['are']:.3f}" for row in json.load(open(f"{out}/{name}/report.json"))["by_obstacles"])
    print(f"{label}: ARE {s['are_average']:.4f} (1-9 obstacles: {by}), brute force {s['brute_force_s_mean']:.2f} s/scene, "
          f"estimator {1e3 * s['estimate_s_mean']:.2f} ms ({s['speedup_of_means']:.0f}x), {s['train_samples']} training samples")
PY
