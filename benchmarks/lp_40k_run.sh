#!/usr/bin/env bash
# Issue 14, item 6: the 40 k sub-task row (20,000 pick_pour scenes). Builds two more camera-less sets of
# $EPISODES scenes (build seeds 2 and 3) side by side, drops the `actor` column that builds gained after
# data/pp5000 and data/pp5000s1 were made (LP does not read it; lerobot's own remove_feature), merges the
# four sets with lerobot's edit tool, repairs the sidecar, checks, then trains the row with the shipped
# recipe (configs/train/lp_tabletop_pick_pour_fast.yaml, one-hot ids) for $MINUTES on one core and benches
# it on the same 100 unseen scenes as the 5 k / 10 k / 20 k rows (benchmarks/lp_datasize_run.sh).
#   EPISODES=5000 MINUTES=50 SCENES=100 bash benchmarks/lp_40k_run.sh
# Needs data/pp$EPISODES and data/pp${EPISODES}s1 from lp_datasize_run.sh. Build wall times go to
# logs/build_datasize.log.
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1
EPISODES=${EPISODES:-5000}; MINUTES=${MINUTES:-50}; SCENES=${SCENES:-100}; SAVE=${SAVE:-1000}
BIN=.venv/bin
A=pp$EPISODES; B=pp${EPISODES}s1; C=pp${EPISODES}s2; D=pp${EPISODES}s3; ALL=pp${EPISODES}x4
mkdir -p logs
source benchmarks/lp_build_lib.sh
without_actor() {  # name -> data/${name}n, the same episodes without the actor column, sidecar repaired
  [ -d data/${1}n ] && return
  $BIN/lerobot-edit-dataset --repo_id local/$1 --root data/$1 --new_repo_id local/${1}n --new_root data/${1}n \
    --operation.type remove_feature --operation.feature_names "['actor']" > logs/strip_$1.log 2>&1
  $BIN/lerobot-lang repair --root data/${1}n --from data/$1 >> logs/strip_$1.log 2>&1
}
build_pick_pour $C 2 "beside the other build" &
build_pick_pour $D 3 "beside the other build" &
wait
without_actor $C
without_actor $D
if [ ! -d data/$ALL ]; then
  start=$(date +%s)
  $BIN/lerobot-edit-dataset --new_repo_id local/$ALL --new_root data/$ALL --operation.type merge \
    --operation.repo_ids "['local/$A', 'local/$B', 'local/${C}n', 'local/${D}n']" \
    --operation.roots "['data/$A', 'data/$B', 'data/${C}n', 'data/${D}n']" > logs/merge_$ALL.log 2>&1
  $BIN/lerobot-lang repair --root data/$ALL --from data/$A --from data/$B --from data/${C}n --from data/${D}n >> logs/merge_$ALL.log 2>&1
  $BIN/lerobot-lang check --root data/$ALL >> logs/merge_$ALL.log 2>&1
  echo "merge + repair + check $ALL: $(( $(date +%s) - start )) s" | tee -a logs/merge_$ALL.log
fi
timeout $((MINUTES * 60)) $BIN/lerobot-train --config_path configs/train/lp_tabletop_pick_pour_fast.yaml \
  --dataset.repo_id=local/$ALL --dataset.root=data/$ALL --policy.object_encoding=onehot --save_freq=$SAVE \
  --output_dir=outputs/train/lp_${ALL}_onehot > logs/train_lp_${ALL}_onehot.log 2>&1 || true
$BIN/lerobot-lang bench lp --policy outputs/train/lp_${ALL}_onehot/checkpoints/last/pretrained_model \
  --out outputs/bench/lp_${ALL}_onehot --task pick_pour --subtask-commands --episodes "$SCENES" \
  --protocols benign --batch-size 2 > logs/bench_lp_${ALL}_onehot.log 2>&1
