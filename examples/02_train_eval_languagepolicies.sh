#!/usr/bin/env bash
# Train LanguagePolicies with unmodified lerobot-train from the repo's config, then evaluate the
# checkpoint with unmodified lerobot-eval in the lang_tabletop sim.
#
#   bash examples/02_train_eval_languagepolicies.sh [DS]          # DS: a `build sim --task pick` dataset
#   STEPS=300 EVAL_EPISODES=2 bash examples/02_train_eval_languagepolicies.sh data/tabletop_pick
# Without DS it builds EPISODES pick demos into OUT/dataset first.
set -euo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
CONFIG=${CONFIG:-$HERE/../configs/train/lp_tabletop_pick.yaml}   # a copy of configs/train/ works too
OUT=${OUT:-outputs/examples/lp_pick}
EPISODES=${EPISODES:-50}           # only used when no DS is given
CAMERA=${CAMERA:-128x128}          # the dataset's and the eval env's camera (HxW)
STEPS=${STEPS:-2000}               # training steps (the config's 30000 is the full run)
BATCH_SIZE=${BATCH_SIZE:-64}
EVAL_EPISODES=${EVAL_EPISODES:-10}
EPISODE_LENGTH=${EPISODE_LENGTH:-}  # eval step limit (empty: the env's default)
MC_SAMPLES=${MC_SAMPLES:-}          # LP's MC-dropout samples at inference (empty: the policy's 250)

DS=${1:-}
if [[ -z $DS ]]; then
  DS=$OUT/dataset
  lerobot-lang build sim --task pick --episodes "$EPISODES" --camera-size "$CAMERA" --out "$DS" --overwrite
fi
REPO_ID=${REPO_ID:-local/$(basename "$DS")}

# lerobot-train refuses an existing output_dir: start clean.
rm -rf "$OUT/train" "$OUT/eval"

# Command-line flags override the YAML (dataset location, length of the run, where it goes).
lerobot-train --config_path "$CONFIG" \
  --dataset.repo_id="$REPO_ID" --dataset.root="$DS" \
  --steps="$STEPS" --batch_size="$BATCH_SIZE" --output_dir="$OUT/train"

CHECKPOINT=$OUT/train/checkpoints/last/pretrained_model
H=${CAMERA%x*}; W=${CAMERA#*x}
lerobot-eval --policy.path="$CHECKPOINT" --policy.device=cpu \
  ${MC_SAMPLES:+--policy.mc_samples="$MC_SAMPLES"} \
  --env.type=lang_tabletop --env.task=pick --env.observation_height="$H" --env.observation_width="$W" \
  ${EPISODE_LENGTH:+--env.episode_length="$EPISODE_LENGTH"} \
  --eval.n_episodes="$EVAL_EPISODES" --eval.batch_size=1 --output_dir="$OUT/eval"

echo "checkpoint: $CHECKPOINT"
echo "eval:       $OUT/eval/eval_info.json (rollout videos in $OUT/eval/videos)"
python -c 'import json, sys; o = json.load(open(sys.argv[1]))["overall"]
print("success %.0f%% over %d episodes" % (o["pc_success"], o["n_episodes"]))' "$OUT/eval/eval_info.json"
