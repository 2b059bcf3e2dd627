"""``lerobot-lang augment asor-clutter`` (alias ``asor``): ASOR's synthetic-clutter streams for any LeRobot dataset."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from lerobot_lang.cli.parsing import require_at_least
from lerobot_lang.sidecar import ASOR_FILE

ASOR_EXAMPLES = """\
features added for --camera observation.images.<cam> (lossless PNG image features):
  observation.images.<cam>_asor_da    O_DA: the demo frame + 1-2 synthetic distractors (fixed per episode)
  observation.images.<cam>_asor_e     O_E: the robot alone (sim render, or frames of --empty-episode)
  observation.images.<cam>_asor_ea    O_EA: O_E + the synthetic target
  observation.images.<cam>_asor_eac   O_EAC: O_E + the target + the distractors of O_DA
  observation.asor_target             int64 [object label, colour label] of the target
labels, sprite source, seed and per-episode placements: OUT/ASOR_FILE

examples:
  lerobot-lang augment asor-clutter --root data/tabletop_pick --out data/tabletop_pick_asor --sprites sim
  lerobot-lang augment asor-clutter --root data/tabletop_pick --out data/pick_asor_real \\
      --sprites /path/to/Accept_Synthetic_Objects_as_Real/objects_grid/proccessed --seed 3
  lerobot-lang augment asor-clutter --root data/my_robot --out data/my_robot_asor --sprites cutouts/ \\
      --camera observation.images.wrist --empty-episode 0 --empty-episode 7

A sprite folder holds <object>/<cell>.png RGBA cut-outs, cells 1..16 of a 4x4 table grid at 224x224
scale (ASOR's objects_grid/proccessed layout; folders 1..8 get ASOR's object/colour names, an
optional labels.json {"<folder>": {"object": ..., "color": ...}} names others).
Train on it with unmodified lerobot-train --dataset.root=OUT --dataset.video_backend=pyav.
('asor' is the old name of this method and still works.)
""".replace("ASOR_FILE", str(ASOR_FILE))


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add ``augment`` and its method ``asor-clutter`` (alias ``asor``)."""
    augment = subparsers.add_parser("augment", help="write an augmented copy of a LeRobot dataset",
                                    description="Write an augmented copy of a LeRobot v3 dataset.")
    methods = augment.add_subparsers(dest="method", required=True, metavar="METHOD")
    parser = methods.add_parser(
        "asor-clutter", aliases=["asor"], help="ASOR synthetic clutter streams (O_DA, O_E, O_EA, O_EAC)",
        description="Add ASOR's synthetic-clutter image streams (Abolghasemi, ch. 5, Fig. 5.1) of one camera as\n"
        "new features of a copy of a LeRobot dataset. Same --seed, same output.",
        epilog=ASOR_EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", required=True, type=Path, metavar="DS", help="the input LeRobot dataset")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR", help="the augmented dataset to create")
    parser.add_argument("--sprites", default="sim", metavar="DIR|sim",
                        help="cut-out folder, or 'sim' for the sim's segmentation renders (default; needs a\n"
                        "'lerobot-lang build sim' dataset)")
    parser.add_argument("--camera", metavar="KEY", help="camera feature to augment (default: the first camera)")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="placement seed (default 0)")
    parser.add_argument("--empty-episode", type=int, action="append", default=[], metavar="I", dest="empty_episodes",
                        help="an empty-table episode whose frames give O_E (repeatable); required unless the\n"
                        "dataset comes from 'lerobot-lang build sim'")
    parser.add_argument("--empty-match", choices=["state", "time"],
                        help="pair each frame with the empty frame of nearest observation.state (default when\n"
                        "the dataset has one) or the time-aligned one")
    parser.add_argument("--repo-id", metavar="ID", help="repo id of the new dataset (default local/<name of --out>)")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing dataset at --out once done")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from lerobot_lang.augment.asor import augment_asor

    require_at_least(args, seed=0)
    report = augment_asor(args.root, args.out, sprites=args.sprites, camera=args.camera, seed=args.seed,
                          empty_episodes=args.empty_episodes, empty_match=args.empty_match,
                          overwrite=args.overwrite, repo_id=args.repo_id,
                          command=shlex.join(["lerobot-lang", *sys.argv[1:]]))
    print(report.summary())
    return 0
