# LanguagePolicies on scripted pick_pour demos (one combined sentence per episode), CPU, unmodified lerobot-train:
#   lerobot-lang build sim --task pick_pour --episodes 600 --seed 0 --out data/tabletop_pick_pour --workers 2
#   lerobot-train --config_path configs/train/lp_tabletop_pick_pour.yaml
dataset:
  repo_id: local/tabletop_pick_pour
  root: data/tabletop_pick_pour
  video_backend: pyav
policy:
  type: languagepolicies
  device: cpu
  push_to_hub: false
  # pick_pour demos are 115-213 steps: T = 224 keeps LP's length/T ratio high (~0.7; LP: 233-414 of 350 for pours).
  max_length: 224
  # combined pick_pour commands reach 20 tokens; LP's 15 would cut off the bowl's description.
  max_tokens: 24
  # LP's 1e-4 left the duration head stuck at its hard-sigmoid floor in our short CPU budget
  # (0 % after 3000 steps); 1e-3 learned (pick: 46.7 % after 6000 steps on 100 demos).
  optimizer_lr: 0.001
env:
  type: lang_tabletop
  task: pick_pour
eval:
  n_episodes: 10
  batch_size: 1
  use_async_envs: false
env_eval_freq: 0
steps: 30000
batch_size: 16
num_workers: 0
save_freq: 500
log_freq: 100
seed: 1000
output_dir: outputs/train/lp_tabletop_pick_pour
