"""``lerobot-lang push``: check a dataset, then upload it with lerobot's push_to_hub and our dataset card."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lerobot_lang.check import CheckReport, check_dataset
from lerobot_lang.errors import InputError
from lerobot_lang.hub import dataset_card, push_dataset, upload_files

EXAMPLES = """\
examples:
  lerobot-lang push --root data/tabletop_pick --repo-id me/tabletop_pick --dry-run
  lerobot-lang push --root data/tabletop_pick --repo-id me/tabletop_pick --private
  lerobot-lang push --root data/tabletop_pick --repo-id me/tabletop_pick --revision v1-clutter

It runs `lerobot-lang check` first and refuses to push a dataset that fails it. The token comes
from huggingface_hub (HF_TOKEN or `hf auth login`) and is never printed. Download it again with
LeRobotDataset("me/tabletop_pick", revision=...), or offline with root=DIR.
Exit code 0: pushed (or listed), 1: the check failed or the hub could not be reached, 2: bad input.
"""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "push",
        help="check a dataset and upload it to the Hugging Face hub (lerobot's push_to_hub)",
        description="Check a LeRobot dataset, then upload it with LeRobotDataset.push_to_hub and a dataset card\n"
        "(sources, protocols, language statistics, build command).",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--root", required=True, type=Path, metavar="DS", help="the dataset directory")
    parser.add_argument("--repo-id", required=True, metavar="ID", help="hub dataset repo, OWNER/NAME")
    parser.add_argument("--private", action="store_true", help="create the repo private")
    parser.add_argument("--revision", metavar="BRANCH", help="push to this branch (created if needed; default main)")
    parser.add_argument("--dry-run", action="store_true", help="list the files to upload and print the card; upload nothing")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from huggingface_hub import get_token
    from huggingface_hub.errors import HFValidationError
    from huggingface_hub.utils import validate_repo_id

    try:
        validate_repo_id(args.repo_id)
    except HFValidationError as error:
        raise InputError(f"--repo-id {args.repo_id!r}: {str(error).splitlines()[0]}") from error
    if "/" not in args.repo_id or args.repo_id.startswith("local/"):
        raise InputError(f"--repo-id {args.repo_id!r} must be OWNER/NAME on the hub (not local/...)")
    report = check_dataset(args.root, repo_id=args.repo_id)
    if not report.ok:
        print(report.summary(), file=sys.stderr)
        print(f"lerobot-lang push: error: refusing to push {report.root}: the check found {len(report.errors)} "
              "error(s) (above)", file=sys.stderr)
        return 1
    if args.dry_run:
        print(_dry_run_text(report.root, args, report, has_token=get_token() is not None))
        return 0
    if get_token() is None:
        raise InputError("no Hugging Face token: run `hf auth login` or set HF_TOKEN")
    return _push(report, args)


def _push(report: CheckReport, args: argparse.Namespace) -> int:
    import httpx

    try:
        push_dataset(report.root, args.repo_id, report, private=args.private, revision=args.revision)
    except (OSError, httpx.HTTPError) as error:  # offline mode, refused connection, HTTP errors (HfHubHTTPError)
        reason = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        print(f"lerobot-lang push: error: cannot push to the hub ({type(error).__name__}): {reason}", file=sys.stderr)
        return 1
    print(f"pushed {report.root} to https://huggingface.co/datasets/{args.repo_id}"
          f"{f' (branch {args.revision})' if args.revision else ''}")
    return 0


def _dry_run_text(root: Path, args: argparse.Namespace, report: CheckReport, has_token: bool) -> str:
    from lerobot.datasets.dataset_metadata import CODEBASE_VERSION

    files = upload_files(root)
    size = sum((root / f).stat().st_size for f in files)
    target = f"datasets/{args.repo_id} ({'private' if args.private else 'public'}, branch {args.revision or 'main'})"
    lines = [f"dry run: the check passed; push_to_hub would upload {len(files)} files ({size / 1e6:.2f} MB) to {target}"]
    lines += [f"  {(root / f).stat().st_size:>12,d}  {f}" for f in files]
    lines += [f"  then README.md (the dataset card below), and it tags the revision {CODEBASE_VERSION}",
              f"token: {'found' if has_token else 'none found: a real push needs HF_TOKEN or `hf auth login`'}",
              "", "---- README.md ----", dataset_card(root, args.repo_id, report)]
    return "\n".join(lines)
