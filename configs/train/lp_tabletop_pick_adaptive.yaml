# Seed 002's adaptive LanguagePolicies trained for counter-orders (issue 14, item 7): perception runs
# at every step on that step's detections, and the sentence switches to an interjection's from its
# frame on. The data mixes benign pick demos with interjections and moved targets
# (benchmarks/lp_adaptive_run.sh builds and merges them):
#   lerobot-lang build sim --task pick --episodes 400 --seed 11 --out data/pick_benign --cameras none
#   lerobot-lang build sim --task pick --episodes 400 --seed 12 --out data/pick_interject --cameras none --protocol interjection
#   lerobot-lang build sim --task pick --episodes 400 --seed 13 --out data/pick_moved --cameras none --protocol disturbance=move
#   lerobot-edit-dataset --repo_id local/pick_adaptive --new_root data/pick_adaptive --operation.type merge \
#     --operation.repo_ids "['local/pick_benign', 'local/pick_interject', 'local/pick_moved']" ...
#   lerobot-lang repair --root data/pick_adaptive --from data/pick_benign --from data/pick_interject --from data/pick_moved
#   OMP_NUM_THREADS=1 timeout 2700 lerobot-train --config_path configs/train/lp_tabletop_pick_adaptive.yaml
# Whole episodes, not LP's sub-task rows: an interjection starts a new sub-task row, and cutting
# there would hide the counter-order from the model.
dataset:
  repo_id: local/pick_adaptive
  root: data/pick_adaptive
  video_backend: pyav
policy:
  type: languagepolicies
  device: cpu
  push_to_hub: false
  adaptive: true
  train_on_subtasks: false
  object_encoding: onehot
  # benign picks are 36-60 steps; a counter-order or a moved target makes them up to ~2x longer.
  max_length: 160
  trajectory_sampling: uniform
  trajectory_batch_size: 128
  optimizer_lr: 0.001
env:
  type: lang_tabletop
  task: pick
eval:
  n_episodes: 10
  batch_size: 1
  use_async_envs: false
env_eval_freq: 0
steps: 100000
batch_size: 8
num_workers: 0
save_freq: 500
log_freq: 50
seed: 1000
output_dir: outputs/train/lp_pick_adaptive
