"""``lerobot-lang build languagepolicies``: LanguagePolicies' raw sub-task JSON as a LeRobot dataset."""

from __future__ import annotations

import argparse
from pathlib import Path

from dataset_builders.languagepolicies import (
    DEFAULT_FPS,
    NORMALIZATION_FILE,
    build_languagepolicies,
)
from lerobot_lang.cli.parsing import (
    SCALE_OUT_HELP,
    add_scale_out_arguments,
    scale_out_from,
)
from lerobot_lang.sidecar import EPISODE_FILES_DIR

MAX_WARNINGS_SHOWN = 20

EXAMPLES = """\
examples:
  lerobot-lang build languagepolicies --src path/to/languagepolicies_sample --out data/lp_sample
  lerobot-lang build languagepolicies --src ~/lp_raw_json --out data/lp_full --workers 2 --overwrite
  lerobot-lang build languagepolicies --src ~/lp_gdrive --out data/lp --allow-pickle   # reads normalization_v2.pkl

Each <scene>_1.json (pick) / <scene>_2.json (pour) becomes one episode: state/action from state/raw
columns [0..5, 30] (action = next state; the last frame holds), task = voice, the one image as a PNG
under OUT/EPISODE_FILES_DIR (not a per-frame video), the plan and the object table in the
dataset's task specs. Sentences our parser reads differently from the recorded target are counted
as warnings.

""".replace("EPISODE_FILES_DIR", str(EPISODE_FILES_DIR)) + SCALE_OUT_HELP


def add_parser(sources: argparse._SubParsersAction) -> None:
    parser = sources.add_parser(
        "languagepolicies",
        help="LanguagePolicies raw demonstration JSON (one episode per sub-task file)",
        description="Convert LanguagePolicies' raw sub-task JSON files (Stepputtis et al. 2020) into one LeRobot "
        "dataset with lerobot's language columns.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--src", required=True, type=Path, metavar="DIR", help="folder (tree) of <scene>_<1|2>.json files")
    parser.add_argument("--out", required=True, type=Path, metavar="OUT", help="dataset directory to create")
    parser.add_argument("--fps", type=int, default=DEFAULT_FPS, metavar="HZ",
                        help=f"frames per second of state/raw (default {DEFAULT_FPS}, LP's control rate)")
    parser.add_argument("--allow-pickle", action="store_true",
                        help=f"allow reading {NORMALIZATION_FILE} (unpickling can run code: trusted data only)")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing dataset at --out once done")
    parser.add_argument("--repo-id", metavar="ID", help="dataset repo id (default local/<name of --out>)")
    add_scale_out_arguments(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    report = build_languagepolicies(args.src, args.out, fps=args.fps, scale=scale_out_from(args), overwrite=args.overwrite,
                                    allow_pickle=args.allow_pickle, repo_id=args.repo_id)
    warnings = getattr(report, "warnings", ())  # a slurm submission has none yet
    for warning in warnings[:MAX_WARNINGS_SHOWN]:
        print(f"warning: {warning}")
    if len(warnings) > MAX_WARNINGS_SHOWN:
        print(f"... and {len(warnings) - MAX_WARNINGS_SHOWN} more warnings (info.warnings of each episode's "
              "task spec in the sidecar)")
    print(report.summary())
    return 0
