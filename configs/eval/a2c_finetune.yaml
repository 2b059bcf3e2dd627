# IL + A2C fine-tuning with VLN-BERT's shaped reward (seed 004 §5.3): the rvlnbert row, and the same
# checkpoint after `lerobot-lang a2c`, scored on the same 100 scenes (issue 16: >= 50 before and after).
#   lerobot-lang bench table --config configs/eval/a2c_finetune.yaml
# Goal (issue 16): the change in success with a 95 % interval on each rate.
name: a2c_finetune
title: "A2C fine-tuning of rvlnbert with the shaped reward (seed 004 §5.3)"
task: pick
episodes: 100
eval_args: [--env.observation_height=64, --env.observation_width=64]
datasets:
  pick_350: {task: pick, episodes: 350, seed: 0, camera_size: 64x64, image_storage: png, workers: 2}
policies:
  rvlnbert: {label: rvlnbert (IL), config: configs/train/rvlnbert_tabletop_pick_cpu.yaml, dataset: pick_350, minutes: 45}
  rvlnbert_a2c: {label: rvlnbert (IL + A2C), a2c: {policy: rvlnbert, dataset: pick_350, updates: 40, episodes_per_update: 2}}
columns:
  benign: benign
metrics: [success, nDTW, SDTW]
order: [rvlnbert, rvlnbert_a2c]
