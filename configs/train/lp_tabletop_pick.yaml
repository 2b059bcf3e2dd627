# LanguagePolicies on scripted `pick` demos, trained with unmodified lerobot-train (CPU):
#   lerobot-lang build sim --task pick --episodes 200 --seed 0 --out data/tabletop_pick --workers 2
#   lerobot-train --config_path configs/train/lp_tabletop_pick.yaml
# Any field can be overridden on the command line, e.g. --steps=2000 --policy.adaptive=true.
# Trained as LP's sub-tasks (each `subtask` row with its sentence and paraphrases), Adam 1e-3 and
# batch 64: the settings of the pick_pour sub-task run in benchmarks/RESULTS.md. LP's own Adam 1e-4
# (the policy's preset) left a 12-minute CPU run at 0 % pick success (RESULTS.md, Deb's comparison).
dataset:
  repo_id: local/tabletop_pick
  root: data/tabletop_pick
  video_backend: pyav
policy:
  type: languagepolicies
  device: cpu
  push_to_hub: false
  # pick demos are 41-60 steps: T = 96 keeps LP's length/T ratio (~0.5; LP: 109-168 of 350).
  # With the default T = 256 the time-averaged losses shrink ~5x against the attention loss.
  max_length: 96
  train_on_subtasks: true
  optimizer_lr: 0.001
env:
  type: lang_tabletop
  task: pick
eval:
  n_episodes: 10
  batch_size: 1
  use_async_envs: false
env_eval_freq: 5000
steps: 30000
batch_size: 64
num_workers: 0
save_freq: 5000
log_freq: 100
seed: 1000
output_dir: outputs/train/lp_tabletop_pick
