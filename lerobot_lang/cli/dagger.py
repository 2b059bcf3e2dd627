"""``lerobot-lang dagger``: DAgger rounds with the scripted expert (:mod:`dataset_builders.dagger`)."""

from __future__ import annotations

import argparse
from dataclasses import fields
from pathlib import Path

DESCRIPTION = """DAgger with the scripted expert (Ross et al. 2011) on a `lerobot-lang build sim` dataset.
Each round rolls the policy out on --episodes fresh scenes of the dataset's task, cameras and
protocols, the expert acting at a step with probability beta (--beta in round 1, times --beta-decay
each round); labels every visited state with the expert's action, replanned from the measured
joints; writes the rollouts with the dataset's features plus the per-frame `actor` column (0 expert,
1 policy; `build sim` writes 0); aggregates them with the previous data (lerobot's
aggregate_datasets); and fine-tunes the checkpoint on the aggregate with an unmodified
`lerobot-train --resume=true` from the checkpoint's training state for --steps more steps (weights,
optimizer, step count and the saved normaliser carry over; a checkpoint without training_state/ is
fine-tuned with --policy.path instead, with a warning). The policy alone is evaluated before round 1 and
after each round (`lerobot-lang bench`'s benign protocol, unseen scenes).

OUT is the aggregated dataset after the last complete round. The work folder (default OUT.dagger)
holds round_<r>/{rollouts,dataset,train,bench}, progress.json (per-round beta, rollout success,
share of steps by the policy, success of the policy alone, checkpoint) and success.png. A killed run
leaves OUT and progress.json at the last complete round; the same command resumes after it."""
EXAMPLES = """examples:
  # 3 rounds of 20 rollouts, 2,000 training steps each, from a checkpoint trained on data/pick
  lerobot-lang dagger --policy outputs/train/fcvn_pick/checkpoints/last/pretrained_model \\
      --root data/pick --out data/pick_dagger --rounds 3 --episodes 20 --steps 2000
  # an ASOR policy: --root is the plain build its asor-clutter copy was made from
  lerobot-lang dagger --policy outputs/train/asor_ea/checkpoints/last/pretrained_model \\
      --root data/pick --out data/pick_dagger --augment asor
  # pass lerobot-train flags to every round's training
  lerobot-lang dagger ... --train-arg=--batch_size=16 --train-arg=--dataset.video_backend=frame_cache
"""


def add_parser(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "dagger", help="DAgger rounds with the scripted expert: roll out, label, aggregate, fine-tune",
        description=DESCRIPTION, epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", type=Path, required=True, help="starting checkpoint (a pretrained_model folder)")
    parser.add_argument("--root", type=Path, required=True, help="the `build sim` dataset the policy was trained on")
    parser.add_argument("--out", type=Path, required=True, help="the aggregated dataset, rewritten after each round")
    parser.add_argument("--rounds", type=int, default=3, help="DAgger rounds (default 3)")
    parser.add_argument("--episodes", type=int, default=20, help="rollouts per round (default 20)")
    parser.add_argument("--beta", type=float, default=0.5,
                        help="probability that the expert acts at a step in round 1 (default 0.5)")
    parser.add_argument("--beta-decay", type=float, default=0.5, help="beta is multiplied by this each round (default 0.5)")
    parser.add_argument("--steps", type=int, default=2000, help="lerobot-train steps per round (default 2000)")
    parser.add_argument("--eval-episodes", type=int, default=20,
                        help="episodes of the policy alone before round 1 and after each round (default 20; 0 skips)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the rollout scenes, mixing and training (default 0)")
    parser.add_argument("--work", type=Path, default=None, help="rounds, checkpoints and progress (default OUT.dagger)")
    parser.add_argument("--train-arg", dest="train_args", action="append", default=[], metavar="FLAG",
                        help="an extra lerobot-train flag for every round, e.g. --train-arg=--batch_size=16 (repeatable)")
    parser.add_argument("--augment", choices=("none", "asor"), default="none",
                        help="asor: train each round on the aggregate's ASOR synthetic-clutter copy (augment "
                             "asor-clutter --sprites sim), as asor_ia / asor_ea need; --root stays the plain build "
                             "(default none)")
    parser.add_argument("--overwrite", action="store_true", help="start afresh, replacing OUT and the work folder")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from dataset_builders.dagger import DaggerConfig, run_dagger

    rows = run_dagger(DaggerConfig(**{f.name: getattr(args, f.name) for f in fields(DaggerConfig)}))
    print(f"{len(rows) - 1} DAgger round(s) done; OUT: {args.out}")
    return 0
