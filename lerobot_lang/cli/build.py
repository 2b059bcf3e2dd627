"""``lerobot-lang build SOURCE``: one LeRobot v3.0 dataset from a source of demonstrations.

Sources: ``sim`` (the scripted expert in lang_tabletop), ``languagepolicies`` (LP's raw JSON) and
``asor-raw`` (ASOR's raw layout; ``asor`` is the old spelling, kept as an alias).
"""

from __future__ import annotations

import argparse
import importlib

SOURCE_MODULES = ("build_sim", "build_languagepolicies", "build_asor_raw")


def add_parser(commands: argparse._SubParsersAction) -> None:
    build = commands.add_parser(
        "build",
        help="build a LeRobot dataset from a source of demonstrations (sim, languagepolicies, asor-raw)",
        description="Build one LeRobot v3.0 dataset (with lerobot's language columns) from a source.",
    )
    sources = build.add_subparsers(dest="source", required=True, metavar="SOURCE")
    for name in SOURCE_MODULES:
        importlib.import_module(f"lerobot_lang.cli.{name}").add_parser(sources)
