# LanguagePolicies on scripted `pick` demos, trained with unmodified lerobot-train (CPU):
#   lerobot-lang build sim --task pick --episodes 200 --seed 0 --out data/tabletop_pick --workers 2
#   lerobot-train --config_path configs/train/lp_tabletop_pick.yaml
# Any field can be overridden on the command line, e.g. --steps=2000 --policy.adaptive=true.
# Every sampled frame trains on its whole episode (see LanguagePoliciesConfig), so one step of
# batch 16 is 16 trajectory draws, as one LP step (Adam 1e-4, batch 16: the policy's preset).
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
env:
  type: lang_tabletop
  task: pick
eval:
  n_episodes: 10
  batch_size: 1
  use_async_envs: false
env_eval_freq: 5000
steps: 30000
batch_size: 16
num_workers: 0
save_freq: 5000
log_freq: 100
seed: 1000
output_dir: outputs/train/lp_tabletop_pick
