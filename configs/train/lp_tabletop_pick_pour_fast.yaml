# LanguagePolicies on scripted pick_pour demos, LP's sub-task unit, with the fast training path:
# LP's own uniform trajectory sampling, 128 trajectories per step (lerobot's frame batch of 8 only
# paces the steps, so data loading stays cheap; LP reads no camera, so build it with --cameras none).
# 128 per step: at a one-hour CPU budget the number of updates limits the controller, and 512 per step
# gave 4x fewer (benchmarks/RESULTS.md, issue 14). The shipped checkpoint
# (lerobot_lang/checkpoints/lp_pick_pour: 100 unseen scenes Pick 0.98 / Pour 0.90 / Seq 0.90) was
# trained with this file and object_encoding=onehot for 50 minutes on one core:
#   lerobot-lang build sim --task pick_pour --episodes 2500 --seed 0 --out data/pp2500 --workers 2 --cameras none
#   OMP_NUM_THREADS=1 timeout 3000 lerobot-train --config_path configs/train/lp_tabletop_pick_pour_fast.yaml \
#     --policy.object_encoding=onehot --save_freq=1000 --output_dir=outputs/train/lp_pp2500_onehot
# Evaluate with LP's two commands: lerobot-lang bench lp --subtask-commands ...
dataset:
  repo_id: local/pp2500
  root: data/pp2500
  video_backend: pyav
policy:
  type: languagepolicies
  device: cpu
  push_to_hub: false
  train_on_subtasks: true
  # picks are 36-60 steps, pours 70-157: T = 160 holds every sub-task without resampling.
  max_length: 160
  trajectory_sampling: uniform
  trajectory_batch_size: 128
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
output_dir: outputs/train/lp_pp2500
