# LanguagePolicies on scripted pick_pour demos, trained as LP's data is organised: each sub-task
# (the pick, then the pour; the dataset's `subtask` rows) is a trajectory of its own with its own
# sentence. Evaluate with LP's two commands: lerobot-lang bench lp --subtask-commands ...
#   lerobot-lang build sim --task pick_pour --episodes 600 --seed 0 --out data/tabletop_pick_pour --workers 2
# LP reads no camera, so it trains on a copy without the video (lerobot would otherwise decode a
# frame per sample for nothing), with our sidecar rebuilt for it (lerobot's tools do not copy it):
#   lerobot-edit-dataset --repo_id local/tabletop_pick_pour --root data/tabletop_pick_pour \
#     --new_repo_id local/tabletop_pick_pour_novideo --new_root data/tabletop_pick_pour_novideo \
#     --operation.type remove_feature --operation.feature_names "['observation.images.top']"
#   lerobot-lang repair --root data/tabletop_pick_pour_novideo --from data/tabletop_pick_pour
#   lerobot-train --config_path configs/train/lp_tabletop_pick_pour_subtasks.yaml
dataset:
  repo_id: local/tabletop_pick_pour_novideo
  root: data/tabletop_pick_pour_novideo
  video_backend: pyav
policy:
  type: languagepolicies
  device: cpu
  push_to_hub: false
  train_on_subtasks: true
  # picks are 36-60 steps, pours 70-157: T = 160 holds every sub-task without resampling.
  max_length: 160
  # 1e-3 rather than LP's 1e-4 for the short CPU budget (see lp_tabletop_pick_pour.yaml).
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
steps: 30000
# 64 rather than LP's 16: on the CPU a step of 64 trajectories costs about 2x one of 16 (measured), so 2x the draws per minute.
batch_size: 64
num_workers: 0
save_freq: 250
log_freq: 100
seed: 1000
output_dir: outputs/train/lp_tabletop_pick_pour_subtasks
