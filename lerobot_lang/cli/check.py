"""``lerobot-lang check``: check that a LeRobot v3.0 dataset directory is complete and consistent."""

from __future__ import annotations

import argparse
from pathlib import Path

from lerobot_lang.check.report import CHECKS

CHECK_EXAMPLES = """\
examples:
  lerobot-lang check --root data/tabletop_pick
  lerobot-lang check --root data/tabletop_pick --json > check.json
  lerobot-lang check --root ~/.cache/huggingface/lerobot/user/ds --repo-id user/ds --no-videos
  lerobot-lang check --root data/tabletop_pick --checks schema,values

checks: metadata, schema (dtypes and shapes of info.json vs the parquet), episodes (lengths and
indices vs the data rows), values (NaN/inf, stats.json min/max), language (lerobot's annotation
validators), videos (first, middle, last frame of each episode decode with pyav), task_spec (the
sentence and paraphrases parse to the recorded spec; datasets built by lerobot-lang only).
Exit code 0: passed, 1: an error was found, 2: bad input (no such dataset, unknown check).
"""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "check",
        help="check a LeRobot dataset: schema, episodes, values, language, videos, task spec",
        description="Check that a LeRobot v3.0 dataset directory is complete and consistent; print its findings.",
        epilog=CHECK_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--root", required=True, type=Path, metavar="DS", help="the dataset directory")
    parser.add_argument("--repo-id", metavar="ID", help="repo id to report (default: the build's, else local/<name>)")
    parser.add_argument("--json", action="store_true", help="print the report as JSON on stdout")
    parser.add_argument("--no-videos", action="store_true", help="skip decoding the videos (the slow part)")
    parser.add_argument("--checks", metavar="A,B", help="run only these checks, comma-separated, of "
                        f"{', '.join(CHECKS)} (default: all); metadata always runs first, because the others need "
                        "what it reads")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from lerobot_lang.check import CheckInputError, check_dataset, select_checks

    checks = None if args.checks is None else [name.strip() for name in args.checks.split(",") if name.strip()]
    try:
        select_checks(checks)
    except CheckInputError as error:
        raise CheckInputError(f"--checks {args.checks!r}: {error}") from error
    report = check_dataset(args.root, repo_id=args.repo_id, videos=not args.no_videos, checks=checks)
    print(report.to_json() if args.json else report.summary())
    return 0 if report.ok else 1
