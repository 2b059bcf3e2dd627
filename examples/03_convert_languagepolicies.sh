#!/usr/bin/env bash
# Convert LanguagePolicies' raw JSON (a folder tree of <scene>_1.json pick / <scene>_2.json pour
# files) into a LeRobot v3.0 dataset, then check it.
#
#   bash examples/03_convert_languagepolicies.sh SRC [OUT]        # default OUT: data/languagepolicies
set -euo pipefail

SRC=${1:?usage: $0 SRC [OUT]  (SRC: a folder of LanguagePolicies <scene>_1.json / <scene>_2.json files)}
OUT=${2:-data/languagepolicies}
WORKERS=${WORKERS:-2}
FPS=${FPS:-20}

# Bad input (malformed JSON, NaN, ...) is one stderr line naming the file and field, exit code 2,
# nothing written. LP's normalization_v2.pkl is refused unless you add --allow-pickle.
lerobot-lang build languagepolicies --src "$SRC" --out "$OUT" --workers "$WORKERS" --fps "$FPS" --overwrite

# Columns, episode index, stats, language columns, sentence vs task spec; exit 0 = passed, 1 = failed.
lerobot-lang check --root "$OUT"

echo "dataset: $OUT (LP's per-sub-task image, plan and raw state: $OUT/meta/lerobot_lang/episode_files/)"
