"""How a build is split into shards and where they run: the options every builder takes (``--workers``,
``--shards``, ``--executor`` and the slurm flags). The work itself is :mod:`dataset_builders.shards`
(datatrove); this module stays light, for the CLI's ``--help``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

EXECUTORS = ("local", "slurm")


@dataclass(frozen=True)
class ScaleOut:
    """How a build is split and where its shards run."""

    workers: int = 1
    """Shards written at once: local processes, or the most slurm array tasks running together."""
    shards: int | None = None
    """Shards (datatrove tasks) the episodes are split into; default ``workers``. More shards than workers
    make smaller restart units and let slurm spread them over nodes."""
    executor: str = "local"
    """``local`` (datatrove's LocalPipelineExecutor) or ``slurm`` (SlurmPipelineExecutor: sbatch jobs)."""
    partition: str | None = None
    """slurm: the partition both jobs are submitted to (required with ``executor="slurm"``)."""
    time: str = "04:00:00"
    """slurm: the time limit of each shard task and of the aggregate job (HH:MM:SS)."""
    cpus: int = 1
    """slurm: cpus per shard task (the writer and encoder use about one)."""
    mem_per_cpu_gb: int = 4
    """slurm: memory per cpu, GB."""

    def __post_init__(self) -> None:
        if self.executor not in EXECUTORS:
            raise ValueError(f"executor must be one of {', '.join(EXECUTORS)}, got {self.executor!r}")
        for name in ("workers", "cpus", "mem_per_cpu_gb") + (("shards",) if self.shards is not None else ()):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        if self.executor == "slurm" and not self.partition:
            raise ValueError("a slurm build needs a partition (--slurm-partition)")

    def shard_count(self, num_episodes: int) -> int:
        return max(1, min(self.shards or self.workers, num_episodes))

    @property
    def distributed(self) -> bool:
        """Whether the build goes through datatrove (more than one shard, or slurm)."""
        return self.executor == "slurm" or (self.shards or self.workers) > 1


@dataclass(frozen=True)
class SlurmSubmission:
    """What a slurm build leaves behind when it returns: two submitted jobs and their scripts."""

    out: Path
    shards: int
    shard_job: str
    aggregate_job: str
    scripts: tuple[Path, ...]

    def summary(self) -> str:
        return (
            f"submitted {self.shards} shard tasks (slurm job {self.shard_job}) and the aggregate job "
            f"{self.aggregate_job}, which publishes {self.out} when every shard is done; scripts: "
            + ", ".join(str(p) for p in self.scripts)
        )


IN_PROCESS = ScaleOut()
"""The default split: one shard, written in the calling process."""


def scale_argv(scale: ScaleOut) -> list[str]:
    """The flags of ``scale`` that a build's recorded command keeps: the split, not where it ran (the
    dataset is the same for any executor)."""
    return ["--workers", str(scale.workers)] + (["--shards", str(scale.shards)] if scale.shards else [])
