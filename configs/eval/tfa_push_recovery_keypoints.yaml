# TFA's recovery after a push (seed 001 Table 4.1), scored on the two rows of
# asor_table_5_1_keypoints.yaml (the motor reading 16 keypoints, --policy.motor_keypoints=16): the same
# checkpoints, no training here. Run that table's vaegan_mdn and tfa rows first.
#   lerobot-lang bench table --config configs/eval/asor_table_5_1_keypoints.yaml --rows vaegan_mdn,tfa
#   lerobot-lang bench table --config configs/eval/tfa_push_recovery_keypoints.yaml
# Goal (issue 16): TFA >= 60 % vs the baseline <= 15 % among the episodes the push hit (paper: 57 % vs 5 %).
name: tfa_push_recovery_keypoints
title: "TFA recovery after a push (seed 001 Table 4.1), the motor reading 16 keypoints"
task: pick
episodes: 100
eval_args: [--env.observation_height=64, --env.observation_width=64]
policies:
  vaegan_mdn: {label: "baseline ([56], vaegan_mdn)", checkpoint: outputs/tables/asor_table_5_1_keypoints/train/vaegan_mdn/checkpoints/last/pretrained_model}
  tfa: {label: TFA, checkpoint: outputs/tables/asor_table_5_1_keypoints/train/tfa/checkpoints/last/pretrained_model}
columns:
  push: push
metrics: [recovered, success]
order: [vaegan_mdn, tfa]
paper:
  vaegan_mdn: {push: 0.05}
  tfa: {push: 0.57}
