# FCVN (Deb, seed 000) on scripted `pick` demos, trained with unmodified lerobot-train (CPU):
#   lerobot-lang build sim --task pick --episodes 200 --seed 0 --out data/tabletop_pick --workers 2
#   lerobot-train --config_path configs/train/fcvn_tabletop_pick.yaml
# "Ours" (language-conditioned attention, Fig. 7) by default; Baseline 1 (Fig. 8):
#   --policy.conditioning=language
# Reuse a trained LanguagePolicies attention instead of training it jointly:
#   --policy.attention_checkpoint=outputs/train/lp_tabletop_pick/checkpoints/last/pretrained_model
# Paper input size: --policy.image_size=224 (the default 128 keeps a step within 50 ms on one core).
# ImageNet ResNet-18 weights (nothing is downloaded): --policy.backbone_weights_path=<resnet18.pth>
# Every sampled frame t arrives with frame t-1 (observation_delta_indices = [-1, 0]).
dataset:
  repo_id: local/tabletop_pick
  root: data/tabletop_pick
  video_backend: pyav
policy:
  type: fcvn
  device: cpu
  push_to_hub: false
  conditioning: attention
  image_size: 128
env:
  type: lang_tabletop
  task: pick
eval:
  n_episodes: 10
  batch_size: 1
  use_async_envs: false
env_eval_freq: 5000
steps: 20000
batch_size: 16
num_workers: 0
save_freq: 5000
log_freq: 100
seed: 1000
output_dir: outputs/train/fcvn_tabletop_pick
