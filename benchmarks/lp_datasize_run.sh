#!/usr/bin/env bash
# Issue 14, item 6: the data-size rows above 5 k sub-tasks. Builds two camera-less pick_pour sets of
# $EPISODES scenes each (build seeds 0 and 1: the seed-0 set's first 2,500 scenes are data/pp2500's),
# merges them with lerobot's own edit tool, then trains the two rows side by side (one core each, the
# shipped recipe: configs/train/lp_tabletop_pick_pour_fast.yaml, one-hot ids, same seed and budget) and
# benches both on the same 100 unseen scenes with LP's two commands.
#   EPISODES=5000 MINUTES=60 SCENES=100 bash benchmarks/lp_datasize_run.sh
# A scene is two sub-tasks: rows of 2*EPISODES (data/pp$EPISODES) and 4*EPISODES (data/pp${EPISODES}x2).
# Build wall times go to logs/build_datasize.log.
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1
EPISODES=${EPISODES:-5000}; MINUTES=${MINUTES:-60}; SCENES=${SCENES:-100}; SAVE=${SAVE:-1000}
BIN=.venv/bin
A=pp$EPISODES; B=pp${EPISODES}s1; AB=pp${EPISODES}x2
mkdir -p logs
source benchmarks/lp_build_lib.sh
build_pick_pour $A 0
build_pick_pour $B 1
if [ ! -d data/$AB ]; then
  $BIN/lerobot-edit-dataset --new_repo_id local/$AB --new_root data/$AB --operation.type merge \
    --operation.repo_ids "['local/$A', 'local/$B']" --operation.roots "['data/$A', 'data/$B']" > logs/merge_$AB.log 2>&1
  $BIN/lerobot-lang repair --root data/$AB --from data/$A --from data/$B >> logs/merge_$AB.log 2>&1
  $BIN/lerobot-lang check --root data/$AB >> logs/merge_$AB.log 2>&1
fi
for name in $A $AB; do
  timeout $((MINUTES * 60)) $BIN/lerobot-train --config_path configs/train/lp_tabletop_pick_pour_fast.yaml \
    --dataset.repo_id=local/$name --dataset.root=data/$name --policy.object_encoding=onehot --save_freq=$SAVE \
    --output_dir=outputs/train/lp_${name}_onehot > logs/train_lp_${name}_onehot.log 2>&1 || true &
done
wait
for name in $A $AB; do
  $BIN/lerobot-lang bench lp --policy outputs/train/lp_${name}_onehot/checkpoints/last/pretrained_model \
    --out outputs/bench/lp_${name}_onehot --task pick_pour --subtask-commands --episodes "$SCENES" \
    --protocols benign --batch-size 2 > logs/bench_lp_${name}_onehot.log 2>&1 &
done
wait
