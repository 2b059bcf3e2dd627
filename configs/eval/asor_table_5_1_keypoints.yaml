# ASOR Table 5.1 with the motor network reading the encoder's keypoints (``motor_keypoints: 16``, ours, not
# the authors'): the same rows, data, budget and scenes as asor_table_5_1.yaml, each row given
# --policy.motor_keypoints=16. Why: the family's latent learns the 350 training layouts and places the
# target 2.4 x worse in unseen scenes (RESULTS.md, issues 15 and 16); a soft arg-max's coordinates do
# not depend on the layout (FCVN's lever, the same RESULTS.md).
#   lerobot-lang bench table --config configs/eval/asor_table_5_1_keypoints.yaml   # -> outputs/tables/asor_table_5_1_keypoints/table.md
name: asor_table_5_1_keypoints
title: "ASOR Table 5.1, the motor reading 16 keypoints: success without / with clutter (seed 001)"
task: pick
episodes: 100
eval_args: [--env.observation_height=64, --env.observation_width=64]
datasets:
  pick_350: {task: pick, episodes: 350, seed: 0, camera_size: 64x64, image_storage: png, workers: 2}
  pick_350_asor: {augment_asor: pick_350}
policies:
  vaegan_mdn: {label: "no attention ([56], vaegan_mdn)", config: configs/train/vaegan_mdn_tabletop_pick_cpu.yaml, dataset: pick_350, minutes: 45, args: [--policy.motor_keypoints=16]}
  tfa: {label: TFA, config: configs/train/tfa_tabletop_pick_cpu.yaml, dataset: pick_350, minutes: 45, args: [--policy.motor_keypoints=16]}
  asor_ia: {label: ASOR-IA, config: configs/train/asor_ia_tabletop_pick_cpu.yaml, dataset: pick_350_asor, minutes: 45, args: [--policy.motor_keypoints=16]}
  asor_ea: {label: ASOR-EA, config: configs/train/asor_ea_tabletop_pick_cpu.yaml, dataset: pick_350_asor, minutes: 45, args: [--policy.motor_keypoints=16]}
columns:
  without clutter: benign
  with clutter (3-D objects): clutter
  visual distractor: visual_distractor
metrics: [success]
order: [vaegan_mdn, tfa, asor_ia, asor_ea]
paper:
  vaegan_mdn: {without clutter: 0.43, with clutter (3-D objects): 0.0}
  tfa: {without clutter: 0.64, with clutter (3-D objects): 0.0}
  asor_ia: {without clutter: 0.66, with clutter (3-D objects): 0.53}
  asor_ea: {without clutter: 0.80, with clutter (3-D objects): 0.75}
