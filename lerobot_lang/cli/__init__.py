"""The ``lerobot-lang`` command: one module per command in this package, nothing else in it.

Each command module has ``add_parser(subparsers)``, which adds its subparser and sets ``run``
(``args -> exit code``). Heavy imports (torch, lerobot, mujoco) happen inside ``run``, so
``--help`` and bad arguments answer at once. Library code raises :mod:`lerobot_lang.errors`;
:func:`main` turns them into one stderr line: bad input exits 2 (nothing was written), a failed
check, an expert that gave up or a failed subprocess exits 1. Library code never imports this package.
``MUJOCO_GL=egl`` (headless) is defaulted by ``lerobot_lang/__init__``, which runs before this module.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from lerobot_lang.cli.parsing import OneLineErrorParser
from lerobot_lang.errors import Failure, InputError

PROG = "lerobot-lang"
COMMAND_MODULES = ("demo", "build", "augment", "check", "repair", "push", "viz", "bench", "a2c", "dagger", "ers",
                   "detect")


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``lerobot-lang`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    from lerobot_lang import video_backend

    video_backend.install()
    try:
        return args.run(args)
    except (InputError, Failure) as error:
        if getattr(error, "details", None):
            print(error.details, file=sys.stderr)
        print(f"{PROG}: error: {one_line(error)}", file=sys.stderr)
        return error.exit_code


def one_line(error: BaseException) -> str:
    """The error's message on one line (multi-line messages keep their first line)."""
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineErrorParser(
        prog=PROG,
        description="Language-conditioned imitation learning for LeRobot: datasets, augmentation, checks, "
        "benchmarks, rerun, RL fine-tuning, ERS.",
        epilog="Run 'lerobot-lang COMMAND --help' for a command's options.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(f"lerobot_lang.cli.{name}").add_parser(commands)
    return parser
