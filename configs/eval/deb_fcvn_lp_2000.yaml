# Deb's comparison (seed 000, Table 1): FCVN with language only < FCVN with LP's attention <
# LanguagePolicies. The paper rates them on a Likert scale (0.56 < 1.63 < 4.45); we compare pick
# success on the same 100 unseen scenes, every row trained on the same 2,000 demos for 45 minutes of one core
# (deb_fcvn_lp.yaml: 350; on 350 FCVN-attention picked 0.72 of its training scenes and 0.19 of unseen ones, RESULTS.md).
#   lerobot-lang bench table --config configs/eval/deb_fcvn_lp_2000.yaml
# Goal (issue 16): the same order in success rate, each gap >= 20 points.
name: deb_fcvn_lp_2000
title: "Deb Table 1: FCVN language-only < FCVN attention < LanguagePolicies (seed 000), 2,000 demos"
task: pick
episodes: 100
eval_args: [--env.observation_height=64, --env.observation_width=64]
datasets:
  pick_2000: {task: pick, episodes: 2000, seed: 0, camera_size: 64x64, image_storage: png, workers: 2}
policies:
  fcvn_language: {label: FCVN language-only, config: configs/train/fcvn_tabletop_pick_cpu.yaml, args: [--policy.conditioning=language], dataset: pick_2000, minutes: 45}
  fcvn_attention: {label: FCVN attention, config: configs/train/fcvn_tabletop_pick_cpu.yaml, args: [--policy.conditioning=attention], dataset: pick_2000, minutes: 45}
  languagepolicies: {label: LanguagePolicies, config: configs/train/lp_tabletop_pick.yaml, dataset: pick_2000, minutes: 45}
columns:
  benign: benign
metrics: [success]
order: [fcvn_language, fcvn_attention, languagepolicies]
paper:
  fcvn_language: {benign: "Likert 0.56"}
  fcvn_attention: {benign: "Likert 1.63"}
  languagepolicies: {benign: "Likert 4.45"}
