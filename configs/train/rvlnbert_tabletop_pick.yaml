# Recurrent VLN-BERT-style policy (seed 004) on scripted `pick` demos, unmodified lerobot-train (CPU):
#   lerobot-lang build sim --task pick --episodes 200 --seed 0 --out data/tabletop_pick --workers 2
#   lerobot-train --config_path configs/train/rvlnbert_tabletop_pick.yaml
# Every sampled frame t arrives with frames t-7..t (observation/action_delta_indices, n_steps = 8):
# forward runs the state token through that window (truncated BPTT; see RVLNBertConfig).
# IL + A2C fine-tuning with the shaped reward afterwards: lerobot-lang a2c --help
dataset:
  repo_id: local/tabletop_pick
  root: data/tabletop_pick
  video_backend: pyav
policy:
  type: rvlnbert
  device: cpu
  push_to_hub: false
  n_steps: 8
env:
  type: lang_tabletop
  task: pick
eval:
  n_episodes: 10
  batch_size: 1
  use_async_envs: false
env_eval_freq: 5000
steps: 20000
batch_size: 16
num_workers: 0
save_freq: 5000
log_freq: 100
seed: 1000
output_dir: outputs/train/rvlnbert_tabletop_pick
