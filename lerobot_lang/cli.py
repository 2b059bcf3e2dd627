"""The ``lerobot-lang`` command.

Each command is a function that adds its subparser and sets ``run`` (``args -> exit code``); add
new ones to ``COMMANDS`` (top level: ``augment``, ``check``, ``viz``, ``ers`` ...) or
``BUILD_SOURCES`` (``build <source>``: ``languagepolicies`` ...). Heavy imports (torch, lerobot,
mujoco) happen inside ``run``. Bad input is reported as one line on stderr with exit code 2,
before anything is written. ``MUJOCO_GL=egl`` (headless) is defaulted by ``lerobot_lang/__init__``,
which runs before this module.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

USAGE_ERROR = 2


class UsageError(Exception):
    """Bad command-line input, reported as one line with exit code 2."""


class OneLineErrorParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are a single stderr line (exit code 2), without the usage block."""

    def error(self, message: str):
        self.exit(USAGE_ERROR, f"{self.prog}: error: {message} (see --help)\n")


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``lerobot-lang`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except UsageError as error:
        print(f"{parser.prog}: error: {error}", file=sys.stderr)
        return USAGE_ERROR


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineErrorParser(
        prog="lerobot-lang",
        description="Language-conditioned imitation learning for LeRobot: dataset builders and tools.",
        epilog="Run 'lerobot-lang COMMAND --help' for a command's options.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add_command in COMMANDS:
        add_command(commands)
    return parser


# ---------------------------------------------------------------- build


def add_build(commands: argparse._SubParsersAction) -> None:
    build = commands.add_parser(
        "build",
        help="build a LeRobot dataset from a source of demonstrations",
        description="Build one LeRobot v3.0 dataset (with lerobot's language columns) from a source.",
    )
    sources = build.add_subparsers(dest="source", required=True, metavar="SOURCE")
    for add_source in BUILD_SOURCES:
        add_source(sources)


BUILD_SIM_EXAMPLES = """\
protocols (repeat --protocol for several):
  clutter[=N]                 N real 3D distractors, 0..8 (bare: 2)
  disturbance[=move|knock]    the target is moved, or a held cup knocked away, mid-episode (bare: move)
  illumination                random light colour and direction
  vocabulary=train|heldout    train words or LanguagePolicies' held-out test words
  interjection                the command changes to another target mid-episode

examples:
  lerobot-lang build sim --task pick --episodes 200 --seed 0 --out data/tabletop_pick
  lerobot-lang build sim --task pour --episodes 100 --seed 1 --out data/pour_clutter \\
      --workers 2 --protocol clutter=3 --protocol illumination
  lerobot-lang build sim --task push --episodes 20 --seed 0 --out data/push --camera-size 96x128 --overwrite

The dataset loads with LeRobotDataset(repo_id, root=OUT, video_backend="pyav") and trains with
lerobot-train --dataset.repo_id=REPO_ID --dataset.root=OUT --dataset.video_backend=pyav.
"""


def add_build_sim(sources: argparse._SubParsersAction) -> None:
    from dataset_builders.sim import TASKS

    parser = sources.add_parser(
        "sim",
        help="scripted-expert demos in the MuJoCo tabletop",
        description="Record successful scripted-expert demos of one tabletop task as a LeRobot dataset. "
        "Failed expert rollouts are re-drawn; the expert success rate is printed at the end.",
        epilog=BUILD_SIM_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--task", required=True, choices=TASKS, help="the task to demonstrate")
    parser.add_argument("--episodes", required=True, type=int, metavar="N", help="number of successful demos to keep")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="build seed: same seed, same demos (default 0)")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR", help="dataset directory to create")
    parser.add_argument(
        "--workers", type=int, default=1, metavar="K", help="worker processes, one shard of episodes each (default 1)"
    )
    parser.add_argument(
        "--camera-size", type=parse_camera_size, default=(128, 128), metavar="HxW", help="image size (default 128x128)"
    )
    parser.add_argument(
        "--protocol", action="append", default=[], metavar="NAME[=VALUE]", help="perturbation protocol (see below)"
    )
    parser.add_argument(
        "--overwrite", action="store_true", help="replace an existing dataset at --out once the new one is complete"
    )
    parser.add_argument("--repo-id", metavar="ID", help="dataset repo id (default local/<name of --out>)")
    parser.set_defaults(run=run_build_sim)


def parse_camera_size(text: str) -> tuple[int, int]:
    """Parse ``HxW`` (e.g. ``128x96``) into ``(height, width)``."""
    height, sep, width = text.lower().partition("x")
    if not (sep and height.strip().isdigit() and width.strip().isdigit()):
        raise argparse.ArgumentTypeError(f"expected HxW such as 128x128, got {text!r}")
    return int(height), int(width)


def run_build_sim(args: argparse.Namespace) -> int:
    from dataset_builders.sim import BuildInputError, ExpertGaveUp, build_sim
    from lerobot_lang.envs.protocols import parse_protocols

    try:
        protocol = parse_protocols(args.protocol)
    except ValueError as error:
        raise UsageError(error) from error
    try:
        report = build_sim(
            task=args.task,
            episodes=args.episodes,
            seed=args.seed,
            out=args.out,
            workers=args.workers,
            camera_size=args.camera_size,
            protocol=protocol,
            overwrite=args.overwrite,
            repo_id=args.repo_id,
        )
    except (BuildInputError, FileExistsError) as error:
        raise UsageError(error) from error
    except ExpertGaveUp as error:
        print(f"lerobot-lang: error: {error}", file=sys.stderr)
        return 1
    print(report.summary())
    return 0


COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [add_build]
BUILD_SOURCES: list[Callable[[argparse._SubParsersAction], None]] = [add_build_sim]
