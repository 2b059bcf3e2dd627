"""``lerobot-lang a2c``: IL + A2C fine-tuning of an rvlnbert checkpoint (:mod:`lerobot_lang.rl.a2c`)."""

from __future__ import annotations

import argparse
import json
from dataclasses import fields
from pathlib import Path

from lerobot_lang.cli.parsing import parse_camera_size
from lerobot_lang.tasks import TASKS

DESCRIPTION = """IL + A2C fine-tuning of an rvlnbert checkpoint in lang_tabletop with VLN-BERT's shaped reward
(seed 004 §3.4, B.4-B.5), scaled down. Writes OUT/pretrained_model (the fine-tuned policy with its
processors), OUT/a2c_head.pt (critic and log_std), OUT/log.jsonl (one line per update) and
OUT/summary.json (greedy success rate and shaped return on --eval-episodes fixed seeds, before and
after); everything goes to OUT.tmp first and is renamed at the end."""
EXAMPLES = """examples:
  # fine-tune a lerobot-train checkpoint for 50 updates of 2 episodes each
  lerobot-lang a2c --policy outputs/train/rvlnbert_tabletop_pick/checkpoints/last/pretrained_model \\
      --dataset data/tabletop_pick --out outputs/a2c/rvlnbert_pick --updates 50
  # a quick check: 2 updates, 1 short episode each, 2 evaluation episodes before and after
  lerobot-lang a2c --policy <ckpt> --dataset <data> --out /tmp/a2c --updates 2 \\
      --episodes-per-update 1 --max-steps 20 --eval-episodes 2
"""


def add_parser(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "a2c", help="fine-tune an rvlnbert checkpoint with IL + A2C on the shaped reward (VLN-BERT's recipe)",
        description=DESCRIPTION, epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", type=Path, required=True, help="rvlnbert checkpoint folder (pretrained_model)")
    parser.add_argument("--dataset", type=Path, required=True,
                        help="LeRobot dataset root for the IL loss (built by lerobot-lang build)")
    parser.add_argument("--out", type=Path, required=True, help="output folder (must not exist unless --overwrite)")
    parser.add_argument("--overwrite", action="store_true", help="replace --out if it exists")
    parser.add_argument("--task", default="pick", choices=TASKS,
                        help="env task (default pick)")
    parser.add_argument("--updates", type=int, default=20, help="optimizer updates (default 20)")
    parser.add_argument("--episodes-per-update", type=int, default=2, help="rollouts per update (default 2)")
    parser.add_argument("--max-steps", type=int, default=80, help="time limit of a rollout in steps (default 80)")
    parser.add_argument("--eval-episodes", type=int, default=4,
                        help="greedy episodes before and after (default 4; 0 skips)")
    parser.add_argument("--camera-size", type=parse_camera_size, default=(64, 64),
                        help="HxW of the env camera (default 64x64)")
    parser.add_argument("--lr", type=float, default=1e-5, help="AdamW learning rate (VLN-BERT 1e-5)")
    parser.add_argument("--gamma", type=float, default=0.9, help="discount (VLN-BERT 0.9)")
    parser.add_argument("--entropy-coef", type=float, default=0.01, help="entropy bonus (VLN-BERT 0.01)")
    parser.add_argument("--il-weight", type=float, default=0.2, help="weight of the IL loss (VLN-BERT mlWeight 0.2)")
    parser.add_argument("--il-batch-size", type=int, default=4, help="dataset windows per IL loss (default 4)")
    parser.add_argument("--init-log-std", type=float, default=-2.0,
                        help="initial log std of the Gaussian actions (normalised units)")
    parser.add_argument("--seed", type=int, default=0, help="seed of torch and of the rollout scenes")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from lerobot_lang.rl.a2c import A2CConfig, fine_tune

    summary = fine_tune(A2CConfig(**{f.name: getattr(args, f.name) for f in fields(A2CConfig)}))
    print(json.dumps(summary))
    return 0
