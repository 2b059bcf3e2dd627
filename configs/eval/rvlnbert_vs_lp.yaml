# The recurrent state-token policy (seed 004's VLN-BERT-style rvlnbert) against LanguagePolicies:
# benign sentences, LP's held-out test words, and counter-orders (the command changes to another
# target mid-episode). Success, nDTW and SDTW of the TCP path against the scripted expert's (d_th 0.1 m).
#   lerobot-lang bench table --config configs/eval/rvlnbert_vs_lp.yaml
# Goal (issue 16): success, nDTW and SDTW for both; rvlnbert >= LP under counter-orders.
# The third row is rvlnbert trained for counter-orders: the 350 clean demos merged with 350 demos in
# which the command changes mid-episode (`build sim --protocol interjection`, other scenes: seed 1000);
# a frame's task is the command in force there. It gets the updates the plain rvlnbert row made in
# its 45 minutes (14,400 steps of 32), so the two rows differ only in their data.
name: rvlnbert_vs_lp
title: "rvlnbert vs LanguagePolicies: benign / unseen words / counter-orders (seed 004)"
task: pick
episodes: 100
eval_args: [--env.observation_height=64, --env.observation_width=64]
datasets:
  pick_350: {task: pick, episodes: 350, seed: 0, camera_size: 64x64, image_storage: png, workers: 2}
  pick_350_counter: {task: pick, episodes: 350, seed: 1000, camera_size: 64x64, image_storage: png, protocol: interjection, workers: 2}
  pick_700_mixed: {merge: [pick_350, pick_350_counter]}
policies:
  languagepolicies: {label: LanguagePolicies, config: configs/train/lp_tabletop_pick.yaml, dataset: pick_350, minutes: 45}
  rvlnbert: {label: rvlnbert, config: configs/train/rvlnbert_tabletop_pick_cpu.yaml, dataset: pick_350, minutes: 45}
  rvlnbert_counter: {label: "rvlnbert, + 350 counter-order demos", config: configs/train/rvlnbert_tabletop_pick_cpu.yaml, dataset: pick_700_mixed, steps: 14400}
columns:
  benign: benign
  unseen words: heldout
  counter-orders: interjection
metrics: [success, nDTW, SDTW]
