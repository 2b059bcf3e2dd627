#!/usr/bin/env bash
# Issue 14, item 7: adaptive LanguagePolicies trained for counter-orders. Builds three camera-less pick
# sets (benign, interjection, target moved), merges them with lerobot's own edit tool, repairs the
# sidecar, trains with configs/train/lp_tabletop_pick_adaptive.yaml (one core) and runs the 50 unseen
# pick scenes under benign, disturbance and interjection.
#   EPISODES=400 MINUTES=45 SCENES=50 bash benchmarks/lp_adaptive_run.sh
# The one-shot arm is benched by the caller on the same scenes (same --task pick, eval seed and protocols):
#   lerobot-lang bench lp --policy ONE_SHOT_CKPT --out outputs/bench/lp_pick_oneshot --task pick \
#     --episodes 50 --protocols benign,disturbance,interjection --batch-size 2
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL=egl HF_HUB_OFFLINE=1 OMP_NUM_THREADS=1
EPISODES=${EPISODES:-400}; MINUTES=${MINUTES:-45}; SCENES=${SCENES:-50}
BIN=.venv/bin
build() {  # name seed protocol-args...
  local name=$1 seed=$2; shift 2
  [ -d data/$name ] || $BIN/lerobot-lang build sim --task pick --episodes "$EPISODES" --seed "$seed" \
    --out data/$name --repo-id local/$name --cameras none "$@"
}
build pick_benign 11
build pick_interject 12 --protocol interjection
build pick_moved 13 --protocol disturbance=move
if [ ! -d data/pick_adaptive ]; then
  $BIN/lerobot-edit-dataset --new_repo_id local/pick_adaptive --new_root data/pick_adaptive --operation.type merge \
    --operation.repo_ids "['local/pick_benign', 'local/pick_interject', 'local/pick_moved']" \
    --operation.roots "['data/pick_benign', 'data/pick_interject', 'data/pick_moved']"
  $BIN/lerobot-lang repair --root data/pick_adaptive --from data/pick_benign --from data/pick_interject --from data/pick_moved
  $BIN/lerobot-lang check --root data/pick_adaptive
fi
timeout $((MINUTES * 60)) $BIN/lerobot-train --config_path configs/train/lp_tabletop_pick_adaptive.yaml \
  > logs/train_lp_pick_adaptive.log 2>&1 || true
$BIN/lerobot-lang bench lp --policy outputs/train/lp_pick_adaptive/checkpoints/last/pretrained_model \
  --out outputs/bench/lp_pick_adaptive --task pick --episodes "$SCENES" \
  --protocols benign,disturbance,interjection --batch-size 2 > logs/bench_lp_pick_adaptive.log 2>&1
