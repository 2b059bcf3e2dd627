# LanguagePolicies on scripted pick_pour demos, LP's sub-task unit, with the fast training path:
# LP's own uniform trajectory sampling, 512 trajectories per step (lerobot's frame batch of 8 only
# paces the steps, so data loading stays cheap; LP reads no camera). The shipped checkpoint
# (lerobot_lang/checkpoints/lp_pick_pour) was trained with this file and object_encoding=onehot:
#   lerobot-lang build sim --task pick_pour --episodes 1200 --seed 0 --out data/pp1200 --workers 2
#   OMP_NUM_THREADS=1 timeout 3600 lerobot-train --config_path configs/train/lp_tabletop_pick_pour_fast.yaml \
#     --policy.object_encoding=onehot --output_dir=outputs/train/lp_pp1200_onehot
# Evaluate with LP's two commands: lerobot-lang bench lp --subtask-commands ...
dataset:
  repo_id: local/pp1200
  root: data/pp1200
  video_backend: pyav
policy:
  type: languagepolicies
  device: cpu
  push_to_hub: false
  train_on_subtasks: true
  # picks are 36-60 steps, pours 70-157: T = 160 holds every sub-task without resampling.
  max_length: 160
  trajectory_sampling: uniform
  trajectory_batch_size: 512
  # 1e-3 rather than LP's 1e-4 for a one-hour CPU budget (see lp_tabletop_pick_pour.yaml).
  optimizer_lr: 0.001
env:
  type: lang_tabletop
  task: pick_pour
  subtask_commands: true
eval:
  n_episodes: 10
  batch_size: 1
  use_async_envs: false
env_eval_freq: 0
steps: 100000
batch_size: 8
num_workers: 0
save_freq: 250
log_freq: 50
seed: 1000
output_dir: outputs/train/lp_pp1200
