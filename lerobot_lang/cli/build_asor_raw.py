"""``lerobot-lang build asor-raw`` (alias ``asor``): ASOR's raw robot demos as a LeRobot dataset."""

from __future__ import annotations

import argparse
from pathlib import Path

from dataset_builders.asor import DEFAULT_FPS, build_asor
from lerobot_lang.cli.parsing import (
    SCALE_OUT_HELP,
    add_scale_out_arguments,
    parse_camera_size,
    scale_out_from,
)

EXAMPLES = """\
examples:
  lerobot-lang build asor-raw --src ~/asor_raw --out data/asor
  lerobot-lang build asor-raw --src ~/asor_raw --out data/asor_128 --resize 128x128 --fps 10 --overwrite

Layout: SRC/<task>_task_annotation.csv, SRC/<task>/<dem>-joints.npy, SRC/<task>/<dem>/robot/camera-N/<t>.jpg.
One episode per annotated demo; cameras become observation.images.camera_N. Each joint row takes the
nearest image of each camera within --tolerance; rows lacking one are dropped, unmatched images ignored.
('asor' is the old name of this source and still works.)

""" + SCALE_OUT_HELP


def add_parser(sources: argparse._SubParsersAction) -> None:
    parser = sources.add_parser(
        "asor-raw",
        aliases=["asor"],
        help="ASOR / Pay-Attention raw robot demos (jpg cameras + joints.npy + annotation csv)",
        description="Convert ASOR's raw demonstrations (Abolghasemi & Boloni) into one LeRobot dataset.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--src", required=True, type=Path, metavar="DIR", help="the ASOR dataset root")
    parser.add_argument("--out", required=True, type=Path, metavar="OUT", help="dataset directory to create")
    parser.add_argument("--fps", type=int, default=DEFAULT_FPS, metavar="HZ", help=f"frame rate (default {DEFAULT_FPS})")
    parser.add_argument("--tolerance", type=float, metavar="DT",
                        help="max |image - joint row| timestamp gap (default: half the median joint-row spacing)")
    parser.add_argument("--resize", type=parse_camera_size, metavar="HxW", help="resize every image (default: keep)")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing dataset at --out once done")
    parser.add_argument("--repo-id", metavar="ID", help="dataset repo id (default local/<name of --out>)")
    add_scale_out_arguments(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    report = build_asor(args.src, args.out, fps=args.fps, tolerance=args.tolerance, resize=args.resize,
                        overwrite=args.overwrite, repo_id=args.repo_id, scale=scale_out_from(args))
    print(report.summary())
    return 0
