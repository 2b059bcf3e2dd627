# CPU preset of FCVN (issue 15, item 3): the four-conv trunk (backbone: small, 128 features) instead of
# ResNet-18, frames resized to 64x64, 32 samples a step; the paper's sizes are fcvn_tabletop_pick.yaml with
# --policy.image_size=224. Frames through the decoded-frame cache. The network predicts
# the next command's change from the joints (residual_action), not the command, ten commands at a
# time, blended at replay by ACT's temporal ensembling.
#   lerobot-lang build sim --task pick --episodes 350 --seed 0 --out data/tabletop_pick_64 --camera-size 64x64 --workers 2
#   lerobot-train --config_path configs/train/fcvn_tabletop_pick_cpu.yaml
dataset:
  repo_id: local/tabletop_pick_64
  root: data/tabletop_pick_64
  video_backend: frame_cache
policy:
  type: fcvn
  device: cpu
  push_to_hub: false
  conditioning: attention
  backbone: small
  small_pooling: spatial_softmax  # where things are, not only what (RESULTS.md, issue 15 levers)
  image_size: 64
  state_input: true        # the joints join the head (not Deb's; RESULTS.md, issue 15 levers)
  optimizer_lr: 0.001      # 1e-4 fits 10 demos 3x slower (benchmarks/fit_probe.py, RESULTS.md)
  residual_action: true    # predict the change from the current joints (not Deb's; RESULTS.md, issue 15 memorise)
  chunk_size: 10           # ACT's action chunks (not Deb's): 3 / 10 replayed vs 1 / 10 without (RESULTS.md, issue 15)
  n_action_steps: 1         # a chunk every step, blended by ACT's temporal ensembling:
  temporal_ensemble_coeff: 0.01  # FCVN-attention replays 8 / 10 with it, 4 / 10 without (RESULTS.md)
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
output_dir: outputs/train/fcvn_tabletop_pick_cpu
