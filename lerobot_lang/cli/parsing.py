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


SCALE_OUT_HELP = """\
scale-out: the episodes are split into --shards shards (default --workers), each written by one datatrove
task, then merged with lerobot's aggregate_datasets, as in lerobot's examples/port_datasets. Shards wait
in .<OUT>.shards/ next to OUT: a rerun of the same command skips the shards that are already complete.
--executor slurm submits the shards as an sbatch array job and the merge as a job that waits for it
(afterok), and returns; the dataset appears at OUT when the merge job ends. The job scripts and logs
are under .<OUT>.shards/logs/{write,aggregate}/ (launch_script.slurm). The dataset is the same for
any --workers, --shards and --executor.
"""


def add_scale_out_arguments(parser: argparse.ArgumentParser) -> None:
    """``--workers``, ``--shards``, ``--executor`` and the slurm flags of every builder."""
    group = parser.add_argument_group("scale-out (datatrove; see below)")
    group.add_argument("--workers", type=int, default=1, metavar="K",
                       help="shards written at once: local processes, or running slurm tasks (default 1)")
    group.add_argument("--shards", type=int, metavar="N",
                       help="shards (datatrove tasks) the episodes are split into (default: --workers)")
    group.add_argument("--executor", choices=("local", "slurm"), default="local",
                       help="run the shards here (default) or submit them to slurm with sbatch")
    group.add_argument("--slurm-partition", metavar="NAME", help="slurm partition (required with --executor slurm)")
    group.add_argument("--slurm-time", default="04:00:00", metavar="HH:MM:SS",
                       help="time limit of each slurm task (default 04:00:00)")
    group.add_argument("--slurm-cpus", type=int, default=1, metavar="C", help="cpus per slurm shard task (default 1)")


def scale_out_from(args: argparse.Namespace):
    """The :class:`dataset_builders.scaleout.ScaleOut` of the flags; a bad one is an :class:`InputError`."""
    from dataset_builders.scaleout import ScaleOut

    try:
        return ScaleOut(workers=args.workers, shards=args.shards, executor=args.executor,
                        partition=args.slurm_partition, time=args.slurm_time, cpus=args.slurm_cpus)
    except ValueError as error:
        raise InputError(f"scale-out flags: {error}") from error
