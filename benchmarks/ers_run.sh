#!/usr/bin/env bash
# Issue 16, the ERS row: the brute force's empty-scene ring, labels, the estimator and Table 3.1, in one run.
#   OUT=outputs/ers_bearing bash benchmarks/ers_run.sh
# Knobs: FRAME (bearing: approaches relative to the base's line to the cup, the default; world: the
# labels of 2026-12-14), TRAIN (90 scenes, seeds 0..), TEST (27 scenes, seeds 100000.., the same test
# scenes as RESULTS.md's earlier ERS section), WORKERS (2), LEAF (20), TREES (200).
# Steps are resumable (ers generate labels only the missing scenes). Writes $OUT/ring.md,
# $OUT/leaf.txt, $OUT/eval5/table.md, $OUT/eval6/table.md, $OUT/eval5_50/table.md (50 trees), $OUT/repeat.txt (labels re-run on 3 test scenes).
set -euo pipefail
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} MUJOCO_GL=${MUJOCO_GL:-egl}
BIN=${BIN:-.venv/bin}
OUT=${OUT:-outputs/ers_bearing}
FRAME=${FRAME:-bearing}; TRAIN=${TRAIN:-90}; TEST=${TEST:-27}; WORKERS=${WORKERS:-2}; LEAF=${LEAF:-20}; TREES=${TREES:-200}
mkdir -p "$OUT"
CACHE=$OUT/cache

[[ -f $OUT/ring.md ]] || $BIN/python benchmarks/ers_ring.py --frames world bearing --bearings 12 --workers "$WORKERS" \
  --json "$OUT/ring.json" | tee "$OUT/ring.md"
$BIN/lerobot-lang ers generate --out "$OUT/train" --scenes "$TRAIN" --seed 0 --workers "$WORKERS" --approach-frame "$FRAME" --cache "$CACHE"
$BIN/lerobot-lang ers generate --out "$OUT/test" --scenes "$TEST" --seed 100000 --workers "$WORKERS" --approach-frame "$FRAME" --cache "$CACHE"
[[ -f $OUT/leaf.txt ]] || $BIN/python benchmarks/ers_leaf_size.py --data "$OUT/train" --validation-from $((TRAIN * 4 / 5)) \
  --leaf 5 20 50 150 --trees 200 50 | tee "$OUT/leaf.txt"
$BIN/lerobot-lang ers train --data "$OUT/train" --min-samples-leaf "$LEAF" --trees "$TREES" --out "$OUT/model.skops"
$BIN/lerobot-lang ers train --data "$OUT/train" --min-samples-leaf "$LEAF" --trees "$TREES" --with-empty-ers --cache "$CACHE" --out "$OUT/model6.skops"
$BIN/lerobot-lang ers evaluate --data "$OUT/test" --model "$OUT/model.skops" --out "$OUT/eval5"
$BIN/lerobot-lang ers evaluate --data "$OUT/test" --model "$OUT/model6.skops" --cache "$CACHE" --out "$OUT/eval6"
# the same with 50 trees: the validation sweep above gives the same ARE at a quarter of the trees' time
$BIN/lerobot-lang ers train --data "$OUT/train" --min-samples-leaf "$LEAF" --trees 50 --out "$OUT/model50.skops"
$BIN/lerobot-lang ers evaluate --data "$OUT/test" --model "$OUT/model50.skops" --out "$OUT/eval5_50"
$BIN/lerobot-lang ers plot --data "$OUT/test" --model "$OUT/model.skops" --scenes 2 6 8 --cache "$CACHE" --out "$OUT/plots"
[[ -f $OUT/repeat.txt ]] || $BIN/python benchmarks/ers_repeatability.py --data "$OUT/test" --scenes 1 4 8 --cache "$CACHE" | tee "$OUT/repeat.txt"
