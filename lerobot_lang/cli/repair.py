"""``lerobot-lang repair``: rebuild the sidecar of a dataset that lerobot-edit-dataset changed."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

EXAMPLES = """\
examples:
  lerobot-edit-dataset --repo_id local/pick --root data/pick --new_repo_id local/pick_4 --new_root data/pick_4 \\
      --operation.type delete_episodes --operation.episode_indices "[4]"
  lerobot-lang repair --root data/pick_4 --from data/pick
  lerobot-lang repair --root data/merged --from data/pick_a --from data/pick_b
  lerobot-lang repair --root data/pick --from data/pick_old     # after an in-place edit (lerobot keeps DS_old)

lerobot-edit-dataset (delete_episodes, split, merge, remove_feature, ...) does not copy our
sidecar (task specs, episode files) and renumbers episodes. Every frame keeps its episode_uid
column, so repair finds each episode's task spec, episode files and ASOR draw in the --from datasets (and in DS's own
sidecar, if any) and writes DS's sidecar again, in DS's episode order; `lerobot-lang check` then
passes. The new sidecar is installed atomically and checked; nothing is written if an episode is
in no source. Exit code 0: repaired (or nothing to do), 1: the repaired sidecar failed the check,
2: bad input (not a dataset, no episode_uid column, an episode in no source).
"""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "repair",
        help="rebuild a dataset's task specs after lerobot-edit-dataset (delete, split, merge, remove_feature)",
        description="Rebuild the lerobot-lang sidecar (task specs, episode files, ASOR draws) of a dataset edited by\n"
        "lerobot's tools, matching its episodes to the source datasets' by their episode_uid column.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--root", required=True, type=Path, metavar="DS", help="the edited dataset directory")
    parser.add_argument("--from", dest="sources", action="append", type=Path, default=[], metavar="SRC",
                        help="a dataset DS was made from (repeatable; e.g. each input of a merge)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from lerobot_lang.repair import repair_sidecar

    command = shlex.join(["lerobot-lang", *sys.argv[1:]]) if sys.argv[1:2] == ["repair"] else None
    report = repair_sidecar(args.root, args.sources, command=command)
    print(report.summary())
    return 0
