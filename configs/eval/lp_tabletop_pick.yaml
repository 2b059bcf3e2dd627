# Evaluate a LanguagePolicies checkpoint on lang_tabletop `pick` with unmodified lerobot-eval:
#   lerobot-eval --config_path configs/eval/lp_tabletop_pick.yaml
# CLI flags override the file, e.g. --policy.path=<checkpoint> --env.clutter=2 --policy.mc_samples=50
# (the `policy.path` below is where configs/train/lp_tabletop_pick.yaml leaves its last checkpoint).
policy:
  path: outputs/train/lp_tabletop_pick/checkpoints/last/pretrained_model
  device: cpu
env:
  type: lang_tabletop
  task: pick
eval:
  n_episodes: 50
  batch_size: 1
  use_async_envs: false
output_dir: outputs/eval/lp_tabletop_pick
