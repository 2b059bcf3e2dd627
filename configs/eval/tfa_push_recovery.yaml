# TFA's recovery after a disturbance (seed 001, chapter 4, Table 4.1): the target cup is pushed
# 7-10 cm as the gripper starts to close (--env.disturbance=push); a success after the push is a
# recovery. Only episodes the push actually hit count (info["disturbed"]); the table says how many.
#   lerobot-lang bench table --config configs/eval/tfa_push_recovery.yaml
# Goal (issue 16): TFA >= 60 % vs the baseline <= 15 % among the episodes the push hit (paper: 57 % vs 5 %).
name: tfa_push_recovery
title: "TFA recovery after a push (seed 001 Table 4.1)"
task: pick
episodes: 100
eval_args: [--env.observation_height=64, --env.observation_width=64]
datasets:
  pick_350: {task: pick, episodes: 350, seed: 0, camera_size: 64x64, image_storage: png, workers: 2}
policies:
  vaegan_mdn: {label: "baseline ([56], vaegan_mdn)", config: configs/train/vaegan_mdn_tabletop_pick_cpu.yaml, dataset: pick_350, minutes: 45}
  tfa: {label: TFA, config: configs/train/tfa_tabletop_pick_cpu.yaml, dataset: pick_350, minutes: 45}
columns:
  push: push
metrics: [recovered, success]
order: [vaegan_mdn, tfa]
paper:
  vaegan_mdn: {push: 0.05}
  tfa: {push: 0.57}
