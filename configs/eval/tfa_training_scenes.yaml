# Why the VAE-GAN family picks its training scenes but not unseen ones (issues 15 and 16): TFA in its
# CPU preset trained for the same 45 minutes of one core on 350 or on 2,000 demos (the 2,000 hold the
# 350's scenes: the same --seed), scored on the same 100 unseen scenes. benchmarks/latent_probe.py
# reads how well each checkpoint's latent places the target in seen and in unseen scenes. Two more
# rows: the networks on the camera's 64x64 frames (--policy.image_size=64, the preset's 32 doubled), and
# --policy.motor_keypoints=16 (the motor reads 16 soft arg-max coordinates of the encoder's features
# beside z; ours), the latter asor_table_5_1_keypoints.yaml's TFA row (run it first). Levers on the
# 2,000 demos: the keypoints (tfa_2000_keypoints; task-blind), the keypoints scaled by the task
# (tfa_2000_film_keypoints, motor_keypoints_film), the learning rate decayed to 1e-5 over the ~36,000
# steps 45 minutes hold (tfa_2000_lr_decay, scheduler_decay_steps), and the motor loss alone (tfa_2000_motor_only: every
# visual weight 0, so E learns only what the motor network's loss asks of it; G and D still run, so
# the row gets the same steps as tfa_2000 and differs only in the objective: a diagnostic, not TFA).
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
  tfa_350_keypoints: {label: "TFA + 16 keypoints, 350 demos", checkpoint: outputs/tables/asor_table_5_1_keypoints/train/tfa/checkpoints/last/pretrained_model}
  tfa_2000_64px: {label: "TFA at 64x64, 2,000 demos", config: configs/train/tfa_tabletop_pick_cpu.yaml, dataset: pick_2000, minutes: 45, args: [--policy.image_size=64]}
  tfa_2000_keypoints: {label: "TFA + 16 keypoints, 2,000 demos", config: configs/train/tfa_tabletop_pick_cpu.yaml, dataset: pick_2000, minutes: 45, args: [--policy.motor_keypoints=16]}
  tfa_2000_film_keypoints: {label: "TFA + 16 task-scaled (FiLM) keypoints, 2,000 demos", config: configs/train/tfa_tabletop_pick_cpu.yaml, dataset: pick_2000, minutes: 45, args: [--policy.motor_keypoints=16, --policy.motor_keypoints_film=true]}
  tfa_2000_lr_decay: {label: "TFA, cosine learning-rate decay over 36,000 steps, 2,000 demos", config: configs/train/tfa_tabletop_pick_cpu.yaml, dataset: pick_2000, minutes: 45, args: [--policy.scheduler_decay_steps=36000]}
  tfa_2000_motor_only: {label: "TFA's networks, motor loss only, 2,000 demos", config: configs/train/tfa_tabletop_pick_cpu.yaml, dataset: pick_2000, minutes: 45, args: [--policy.reconstruction_weight=0, --policy.adversarial_weight=0, --policy.feature_matching_weight=0, --policy.prior_weight=0]}
columns:
  unseen scenes: benign
metrics: [success]
order: [tfa_350, tfa_2000]  # the other rows are levers beside them, not an ordering claim
