# CPU preset of asor_ia (issue 15, item 3): frames resized to 32x32 inside the policy (image_size: 32),
# conv widths 8-16-32-64, windows of 4 frames, 16 windows a step; the authors' frames are 128x128
# with widths 128-...-1024 (see asor_ia_tabletop_pick.yaml). Frames through the decoded-frame cache. The MDN's
# Gaussians are diagonal (mdn_sigma), not the authors' isotropic ones.
#   lerobot-lang build sim --task pick --episodes 350 --seed 0 --out data/tabletop_pick_64 --camera-size 64x64 --workers 2
#   lerobot-lang augment asor-clutter --root data/tabletop_pick_64 --out data/tabletop_pick_64_asor --sprites sim
#   lerobot-train --config_path configs/train/asor_ia_tabletop_pick_cpu.yaml
dataset:
  repo_id: local/tabletop_pick_64_asor
  root: data/tabletop_pick_64_asor
  video_backend: frame_cache
policy:
  type: asor_ia
  device: cpu
  push_to_hub: false
  camera_key: observation.images.top
  image_size: 32
  latent_dim: 64
  # 8-16-32-64 since 2026-12-24 (was 16-32-64-64): 215-241 training samples/s against 175-198, and it
  # memorises no worse (RESULTS.md, issue 15: the ASOR types' widths)
  widths: [8, 16, 32, 64]
  sequence_length: 4
  mdn_sigma: diagonal      # one sigma per joint (the authors': one per component; RESULTS.md, issue 15 memorise)
  # issue 15's memorise levers (RESULTS.md): Adam 1e-3, chunks of 10 commands blended by ACT's temporal
  # ensembling, and G / D on each window's last frame only (the motor still reads all 4 frames)
  optimizer_lr: 0.001
  discriminator_lr: 0.001
  chunk_size: 10
  n_action_steps: 1
  temporal_ensemble_coeff: 0.01
  visual_loss_frames: 1
  motor_latent: mean       # the motor net trains on mu_z, what it reads at inference (RESULTS.md, issue 15: 0 -> 6 / 10 replayed)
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
output_dir: outputs/train/asor_ia_tabletop_pick_cpu
