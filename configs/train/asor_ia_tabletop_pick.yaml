# ASOR-IA (seed 001 ch. 5): implicit attention, clean frames reconstructed from cluttered latents.
# Trained with unmodified lerobot-train, evaluated with lerobot-eval --env.type=lang_tabletop (CPU):
#   lerobot-lang build sim ... then: lerobot-lang augment asor-clutter (adds observation.images.top_asor_{da,e,ea,eac})
#   lerobot-train --config_path configs/train/asor_ia_tabletop_pick.yaml
#   lerobot-eval --policy.path=outputs/train/asor_ia_tabletop_pick/checkpoints/last/pretrained_model \
#     --env.type=lang_tabletop --env.task=pick --env.observation_height=64 --env.observation_width=64 \
#     --eval.n_episodes=10 --eval.batch_size=1 [--env.clutter=2]
# Sizes (see VaeGanMdnBaseConfig): d_z 64 as the authors, conv widths 16-32-64-64 (theirs 128-...-1024)
# on 64x64 frames (theirs 128x128), LSTM 3x100, K = 20 Gaussians. Each training sample is a window of
# sequence_length frames; the discriminator has its own Adam stepped inside forward().
dataset:
  repo_id: local/tabletop_pick_64_asor
  root: data/tabletop_pick_64_asor
  video_backend: pyav
policy:
  type: asor_ia
  device: cpu
  push_to_hub: false
  camera_key: observation.images.top
  latent_dim: 64
  widths: [16, 32, 64, 64]
  sequence_length: 4
  optimizer_lr: 0.0003
  discriminator_lr: 0.0003
env:
  type: lang_tabletop
  task: pick
  observation_height: 64
  observation_width: 64
eval:
  n_episodes: 10
  batch_size: 1
  use_async_envs: false
env_eval_freq: 100000
steps: 20000
batch_size: 16
num_workers: 0
save_freq: 5000
log_freq: 100
seed: 1000
output_dir: outputs/train/asor_ia_tabletop_pick
