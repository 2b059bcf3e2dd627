"""Argument parsing shared by the commands: one-line usage errors and value parsers."""

from __future__ import annotations

import argparse

from lerobot_lang.errors import EXIT_INPUT, InputError


class OneLineErrorParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are a single stderr line (exit code 2), without the usage block."""

    def error(self, message: str):
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message} (see --help)\n")


def parse_camera_size(text: str) -> tuple[int, int]:
    """Parse ``HxW`` (e.g. ``128x96``) into ``(height, width)``."""
    height, sep, width = text.lower().partition("x")
    if not (sep and height.strip().isdigit() and width.strip().isdigit()):
        raise argparse.ArgumentTypeError(f"expected HxW such as 128x128, got {text!r}")
    return int(height), int(width)


def require_at_least(args: argparse.Namespace, **lows: int) -> None:
    """Raise :class:`InputError` naming the flag if ``args.<name>`` is below its bound."""
    for name, low in lows.items():
        if getattr(args, name) < low:
            raise InputError(f"--{name.replace('_', '-')} must be >= {low}, got {getattr(args, name)}")


def require_checkpoint(path, flag: str = "--policy") -> None:
    """Raise :class:`InputError` unless ``path`` is a pretrained_model folder."""
    if not (path / "config.json").is_file():
        raise InputError(f"{flag} {path} is not a pretrained_model folder (no config.json)")
