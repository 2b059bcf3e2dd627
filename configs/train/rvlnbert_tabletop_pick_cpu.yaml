# CPU preset of the recurrent VLN-BERT-style policy (issue 15, item 3): windows of 4 frames instead
# of 8, 32 windows a step, Adam 1e-3, the action as the change from the joints (residual_action),
# chunks of 10 commands blended by ACT's temporal ensembling (the memorise proof: 7 / 10 demos replayed
# against 2 / 10 without, RESULTS.md issue 15). Frames through the decoded-frame cache.
#   lerobot-lang build sim --task pick --episodes 350 --seed 0 --out data/tabletop_pick_64 --camera-size 64x64 --workers 2
#   lerobot-train --config_path configs/train/rvlnbert_tabletop_pick_cpu.yaml
dataset:
  repo_id: local/tabletop_pick_64
  root: data/tabletop_pick_64
  video_backend: frame_cache
policy:
  type: rvlnbert
  device: cpu
  push_to_hub: false
  n_steps: 4
  residual_action: true    # action = joints + predicted change (RESULTS.md, issue 15 memorise)
  optimizer_lr: 0.001
  chunk_size: 10           # the next 10 commands from each step's state token (ACT's chunks)
  n_action_steps: 1
  temporal_ensemble_coeff: 0.01
env:
  type: lang_tabletop
  task: pick
  observation_height: 64
  observation_width: 64
eval:
  n_episodes: 10
  batch_size: 1
  use_async_envs: false
env_eval_freq: 5000
steps: 20000
batch_size: 32
num_workers: 0
save_freq: 5000
log_freq: 100
seed: 1000
output_dir: outputs/train/rvlnbert_tabletop_pick_cpu
