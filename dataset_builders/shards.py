"""Builds that scale out: a build's shards are datatrove tasks, merged by lerobot's ``aggregate_datasets``.

The same layout as lerobot's own ``examples/port_datasets``: one datatrove ``PipelineStep`` writes one
shard (a contiguous range of episodes) as a complete LeRobot dataset, and a second, one-task pipeline
that depends on the first merges the shards with :func:`dataset_builders.writer.merge_datasets`
(``aggregate_datasets``), writes the sidecar and lerobot's language columns, checks the result and
publishes it at OUT. Both run on datatrove's ``LocalPipelineExecutor`` (``--executor local``, the
default: ``--workers`` processes at once) or as two dependent ``sbatch`` array jobs on its
``SlurmPipelineExecutor`` (``--executor slurm``; the command returns once the jobs are submitted).

Shards live in ``.<OUT name>.shards/`` next to OUT, with datatrove's logs and, for slurm, the job
scripts. Each shard is written into a ``.partial`` folder and renamed when complete, so a shard
folder either validates (its episode count, frame count and plan match) or does not exist. A rerun
of the same build skips every shard that validates (a killed 45k-file conversion restarts where it
stopped); a different build into the same OUT discards them. The folder is removed once OUT is
published. OUT itself is written atomically, as by every builder (:mod:`lerobot_lang.publish`).

Console: datatrove's own log lines go to ``.<OUT name>.shards/logs/``; the console shows the shards'
progress bars and the build summary, as an in-process build does.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shlex
import shutil
import sys
import types
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path

from datatrove.executor import LocalPipelineExecutor, SlurmPipelineExecutor
from datatrove.pipeline.base import PipelineStep
from datatrove.utils import logging as datatrove_logging
from loguru import logger

from dataset_builders.scaleout import IN_PROCESS, ScaleOut, SlurmSubmission
from dataset_builders.writer import (
    DEFAULT_ROBOT_TYPE,
    RecordsFactory,
    WriteOptions,
    build_record,
    finish_dataset,
    json_default,
    merge_datasets,
    merge_episode_files,
    quiet_build,
    shard_ranges,
    write_frames,
    write_in_process,
)
from lerobot_lang.publish import prepare_output, publish, workspace_for

PLAN_FILE = "plan.json"
ENTRIES_FILE = "shard_entries.json"


def write_sharded(
    make_records: RecordsFactory,
    num_episodes: int,
    out: Path,
    *,
    scale: ScaleOut = IN_PROCESS,
    repo_id: str,
    fps: int,
    build_command: str,
    features: dict | None = None,
    robot_type: str = DEFAULT_ROBOT_TYPE,
    overwrite: bool = False,
    video_codec: str | None = None,
    build_info: dict | None = None,
    image_storage: str = "video",
    fork_workers: bool = False,
) -> Path | SlurmSubmission:
    """Write episodes ``0..num_episodes-1`` of ``make_records`` as one LeRobot dataset at ``out``.

    ``make_records(indices)`` yields the records of those episode indices in order; with more than one
    shard it runs in other processes (or on slurm nodes), so it must be picklable (a module-level
    function or a ``functools.partial`` of one). The data parquet equals that of the in-process build
    of ``make_records(range(num_episodes))``, byte for byte, whatever the shards. Returns the resolved
    ``out``, or a :class:`SlurmSubmission` (the dataset appears when the aggregate job ends).

    ``fork_workers``: local workers are forked from this process, which has imported lerobot already,
    instead of started from datatrove's forkserver (each of which imports lerobot and torch again,
    ~11 s on this machine). Only for records that parse files (the raw converters): a worker that
    renders (the sim's MuJoCo/EGL) or runs torch's thread pools keeps the forkserver.
    """
    if num_episodes < 1:
        raise ValueError(f"num_episodes must be >= 1, got {num_episodes}")
    out = prepare_output(out, overwrite)
    options = WriteOptions(repo_id, fps, features, robot_type, video_codec, image_storage)
    if not scale.distributed:
        return write_in_process(make_records(range(num_episodes)), out, options, build_command, overwrite, build_info)
    plan = ShardPlan.make(out, num_episodes, scale.shard_count(num_episodes), options, build_command)
    plan.prepare()
    write = WriteShard(make_records, plan, options, scale.workers)
    aggregate = AggregateShards(plan, options, build_command, build_info, overwrite)
    if scale.executor == "slurm":
        return _submit_to_slurm(write, aggregate, plan, scale)
    with _datatrove_console_to(plan.logs / "console.log"):
        shards = _QuietLocalExecutor([write], tasks=plan.shards, workers=scale.workers,
                                       logging_dir=str(plan.logs / "write"), skip_completed=False,
                                       start_method="fork" if fork_workers else "forkserver")
        _QuietLocalExecutor([aggregate], tasks=1, workers=1, logging_dir=str(plan.logs / "aggregate"),
                              depends=shards, skip_completed=False).run()
    shutil.rmtree(plan.root, ignore_errors=True)  # the logs too: the build is done
    return out


# ---------------------------------------------------------------- the shard plan


@dataclass(frozen=True)
class ShardPlan:
    """Where a build's shards go and which episodes each holds; ``key`` identifies the build."""

    root: Path
    out: Path
    ranges: tuple[range, ...]
    key: str

    @classmethod
    def make(cls, out: Path, num_episodes: int, shards: int, options: WriteOptions, command: str) -> ShardPlan:
        ranges = tuple(shard_ranges(num_episodes, shards))
        fingerprint = json.dumps([command, asdict(options), [[r.start, r.stop] for r in ranges]], default=str)
        return cls(out.parent / f".{out.name}.shards", out, ranges, hashlib.sha1(fingerprint.encode()).hexdigest())

    @property
    def shards(self) -> int:
        return len(self.ranges)

    @property
    def logs(self) -> Path:
        return self.root / "logs"

    def shard_root(self, rank: int) -> Path:
        return self.root / f"shard-{rank:05d}"

    def prepare(self) -> None:
        """Keep the shards of an earlier run of this same build; discard those of any other."""
        plan_file = self.root / PLAN_FILE
        if self.root.exists() and (not plan_file.is_file() or json.loads(plan_file.read_text())["key"] != self.key):
            shutil.rmtree(self.root)
        self.root.mkdir(parents=True, exist_ok=True)
        plan_file.write_text(json.dumps({"key": self.key, "out": str(self.out), "shards": self.shards}))

    def shard_is_complete(self, rank: int) -> bool:
        """Whether shard ``rank`` holds exactly its episodes: lerobot's info and our entries agree."""
        root = self.shard_root(rank)
        try:
            info = json.loads((root / "meta" / "info.json").read_text())
            entries = json.loads((root / ENTRIES_FILE).read_text())
        except (OSError, ValueError):
            return False
        episodes = len(self.ranges[rank])
        frames = sum(entry["length"] for entry in entries)
        data_files = list((root / "data").rglob("*.parquet"))
        return info.get("total_episodes") == episodes == len(entries) and info.get("total_frames") == frames and bool(data_files)

    def entries(self) -> list[dict]:
        """Every shard's sidecar entries, renumbered to the whole build's episode indices."""
        entries = []
        for rank, indices in enumerate(self.ranges):
            shard = json.loads((self.shard_root(rank) / ENTRIES_FILE).read_text())
            entries += [{**entry, "episode_index": indices.start + entry["episode_index"]} for entry in shard]
        return entries


# ---------------------------------------------------------------- pipeline steps


class WriteShard(PipelineStep):
    """datatrove task ``rank``: write shard ``rank`` of the plan, unless it already validates."""

    name = "write shard"
    type = "lerobot-lang build"

    def __init__(self, make_records: RecordsFactory, plan: ShardPlan, options: WriteOptions, workers: int):
        super().__init__()
        self.make_records, self.plan, self.options, self.workers = make_records, plan, options, workers

    def run(self, data=None, rank: int = 0, world_size: int = 1):
        if self.plan.shard_is_complete(rank):
            logger.info(f"shard {rank} already validates: skipped")
            self.stat_update("skipped")
            return
        final, indices = self.plan.shard_root(rank), self.plan.ranges[rank]
        partial = final.with_name(f"{final.name}.partial-{os.getpid()}")
        for stale in [final, *final.parent.glob(f"{final.name}.partial-*")]:
            shutil.rmtree(stale, ignore_errors=True)
        partial.mkdir(parents=True)
        desc = f"shard {rank} (episodes {indices.start}-{indices.stop - 1})"
        with quiet_build():
            entries = write_frames(self.make_records(indices), partial / "dataset", self.options,
                                   desc=desc, position=rank % self.workers, total=len(indices))
        (partial / "dataset" / ENTRIES_FILE).write_text(json.dumps(entries, default=json_default))
        os.rename(partial / "dataset", final)
        shutil.rmtree(partial)
        self.stat_update("written")


class AggregateShards(PipelineStep):
    """The one-task pipeline after the shards: merge, finish, check and publish OUT; drop the shards."""

    name = "aggregate shards"
    type = "lerobot-lang build"

    def __init__(self, plan: ShardPlan, options: WriteOptions, command: str, build_info: dict | None, overwrite: bool):
        super().__init__()
        self.plan, self.options, self.command = plan, options, command
        self.build_info, self.overwrite = build_info, overwrite

    def run(self, data=None, rank: int = 0, world_size: int = 1):
        plan = self.plan
        missing = [shard for shard in range(plan.shards) if not plan.shard_is_complete(shard)]
        if missing:
            raise RuntimeError(f"shards {missing} of {plan.root} are not complete; rerun the build to write them")
        out = prepare_output(plan.out, self.overwrite)
        roots = [plan.shard_root(rank) for rank in range(plan.shards)]
        entries = plan.entries()
        with quiet_build(), workspace_for(out) as workspace:
            dataset = workspace / "dataset"
            merge_datasets(roots, dataset, self.options.repo_id)
            merge_episode_files(roots, dataset)
            finish_dataset(dataset, entries, workspace, build_record(self.options, self.command, self.build_info, entries))
            publish(dataset, out, workspace, self.overwrite)
        for root in roots:  # a slurm build keeps its logs beside them
            shutil.rmtree(root, ignore_errors=True)


# ---------------------------------------------------------------- executors


def _submit_to_slurm(write: WriteShard, aggregate: AggregateShards, plan: ShardPlan, scale: ScaleOut) -> SlurmSubmission:
    """Submit the shard array job and the aggregate job that waits for it (``afterok``)."""
    common = {"time": scale.time, "partition": scale.partition, "mem_per_cpu_gb": scale.mem_per_cpu_gb,
              "env_command": _slurm_env_command(), "skip_completed": False, "requeue": False}
    shards = SlurmPipelineExecutor([write], tasks=plan.shards, workers=scale.workers, cpus_per_task=scale.cpus,
                                   job_name=f"build-{plan.out.name}", logging_dir=str(plan.logs / "write"), **common)
    merge = SlurmPipelineExecutor([aggregate], tasks=1, cpus_per_task=max(2, scale.cpus), depends=shards,
                                  job_name=f"aggregate-{plan.out.name}", logging_dir=str(plan.logs / "aggregate"),
                                  **common)
    with _datatrove_console_to(plan.logs / "console.log"):
        merge.run()
    return SlurmSubmission(plan.out, plan.shards, str(merge.depends_job_id), str(merge.job_id),
                           (plan.logs / "write" / "launch_script.slurm", plan.logs / "aggregate" / "launch_script.slurm"))


def _slurm_env_command() -> str:
    """The job's environment: this Python's venv (if any) and the renderer and hub settings of this shell."""
    lines = []
    activate = Path(sys.prefix) / "bin" / "activate"
    if sys.prefix != sys.base_prefix and activate.is_file():
        lines.append(f"source {shlex.quote(str(activate))}")
    lines.append(f"export MUJOCO_GL={shlex.quote(os.environ.get('MUJOCO_GL', 'egl'))} HF_HUB_OFFLINE=1")
    return "; ".join(lines)


class _QuietLocalExecutor(LocalPipelineExecutor):
    """datatrove's local executor, whose console lines (each task's, in the workers too) go to
    ``console.log`` in its logging folder: a build's console shows only its progress bars."""

    def _launch_run_for_rank(self, *args, **kwargs):
        with _datatrove_console_to(Path(self.logging_dir.path) / "console.log"):
            return super()._launch_run_for_rank(*args, **kwargs)


@contextlib.contextmanager
def _datatrove_console_to(path: Path) -> Iterator[None]:
    """While it runs, the console sinks datatrove adds (``add_task_logger``, ``setup_default_logger``) write
    to ``path`` instead of stderr; and so do this process's loguru lines. Nested uses restore the outer one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as console:
        _CONSOLES.append(console)
        _send_loguru_console_to(console)
        try:
            yield
        finally:
            _CONSOLES.pop()
            _send_loguru_console_to(_CONSOLES[-1] if _CONSOLES else None)


_CONSOLES: list = []  # the files _datatrove_console_to sends the console to, innermost last


def _send_loguru_console_to(file) -> None:
    logger.remove()
    logger.add(file or sys.stderr, level="DEBUG" if file else "INFO")
    datatrove_logging.sys = types.SimpleNamespace(stderr=file) if file else sys
