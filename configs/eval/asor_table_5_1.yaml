# ASOR Table 5.1 (seed 001, chapter 5): pick success without / with clutter for the no-attention
# baseline ("[56]", vaegan_mdn), TFA, ASOR-IA and ASOR-EA, every row on the same 350 demos (the ASOR
# types on their `augment asor-clutter` copy), the same 45 minutes of one core (issue 16's budget)
# and the same 100 unseen scenes per column.
#   lerobot-lang bench table --config configs/eval/asor_table_5_1.yaml     # -> outputs/tables/asor_table_5_1/table.md
# Goal (issue 16): the paper's ordering; ASOR-EA with clutter >= 0.9 x without; no attention with clutter <= 0.2 x without.
name: asor_table_5_1
title: "ASOR Table 5.1: success without / with clutter (seed 001)"
task: pick
episodes: 100
eval_args: [--env.observation_height=64, --env.observation_width=64]
datasets:
  pick_350: {task: pick, episodes: 350, seed: 0, camera_size: 64x64, image_storage: png, workers: 2}
  pick_350_asor: {augment_asor: pick_350}
policies:
  vaegan_mdn: {label: "no attention ([56], vaegan_mdn)", config: configs/train/vaegan_mdn_tabletop_pick_cpu.yaml, dataset: pick_350, minutes: 45}
  tfa: {label: TFA, config: configs/train/tfa_tabletop_pick_cpu.yaml, dataset: pick_350, minutes: 45}
  asor_ia: {label: ASOR-IA, config: configs/train/asor_ia_tabletop_pick_cpu.yaml, dataset: pick_350_asor, minutes: 45}
  asor_ea: {label: ASOR-EA, config: configs/train/asor_ea_tabletop_pick_cpu.yaml, dataset: pick_350_asor, minutes: 45}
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
