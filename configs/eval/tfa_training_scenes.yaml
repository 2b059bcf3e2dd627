# Why the VAE-GAN family picks its training scenes but not unseen ones (issues 15 and 16): TFA in its
# CPU preset trained for the same 45 minutes of one core on 350 or on 2,000 demos (the 2,000 hold the
# 350's scenes: the same --seed), scored on the same 100 unseen scenes. benchmarks/latent_probe.py
# reads how well each checkpoint's latent places the target in seen and in unseen scenes.
#   lerobot-lang bench table --config configs/eval/tfa_training_scenes.yaml     # -> outputs/tables/tfa_training_scenes/table.md
name: tfa_training_scenes
title: "TFA: 350 vs 2,000 training scenes, the same 45 CPU-minutes"
task: pick
episodes: 100
eval_args: [--env.observation_height=64, --env.observation_width=64]
datasets:
  pick_350: {task: pick, episodes: 350, seed: 0, camera_size: 64x64, image_storage: png, workers: 2}
  pick_2000: {task: pick, episodes: 2000, seed: 0, camera_size: 64x64, image_storage: png, workers: 2}
policies:
  tfa_350: {label: "TFA, 350 demos", config: configs/train/tfa_tabletop_pick_cpu.yaml, dataset: pick_350, minutes: 45}
  tfa_2000: {label: "TFA, 2,000 demos", config: configs/train/tfa_tabletop_pick_cpu.yaml, dataset: pick_2000, minutes: 45}
columns:
  unseen scenes: benign
metrics: [success]
order: [tfa_350, tfa_2000]
