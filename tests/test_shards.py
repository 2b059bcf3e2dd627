"""Builds on datatrove (issue 17): complete shards are skipped on rerun; slurm gets valid sbatch scripts."""

from __future__ import annotations

import functools
import subprocess
from pathlib import Path

import dill
import pytest
from conftest import fake_records

from dataset_builders.scaleout import ScaleOut, SlurmSubmission
from dataset_builders.shards import ShardPlan, WriteShard, write_sharded
from dataset_builders.writer import WriteOptions, write_dataset
from lerobot_lang.sidecar import read_episode_entries

REPO_ID, FPS = "local/shards", 10


def logged_records(indices, *, log: str, fail_at: int | None = None):
    """fake_records that note each episode they make in ``log`` and break at episode ``fail_at``."""
    for index in indices:
        if index == fail_at:
            raise RuntimeError(f"source broke at episode {index}")
        with open(log, "a") as f:
            f.write(f"{index}\n")
        yield from fake_records([index])


def build(make_records, out: Path, scale: ScaleOut):
    return write_sharded(make_records, 5, out, scale=scale, repo_id=REPO_ID, fps=FPS, build_command="pytest shards")


def data_files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted((root / "data").rglob("*.parquet"))}


def test_a_rerun_skips_the_shards_that_validate(tmp_path):
    log, out, scale = tmp_path / "made.txt", tmp_path / "ds", ScaleOut(workers=1, shards=2)  # shards 0-1, 2-4
    with pytest.raises(RuntimeError, match="source broke at episode 3"):
        build(functools.partial(logged_records, log=str(log), fail_at=3), out, scale)
    assert not out.exists() and (tmp_path / ".ds.shards" / "shard-00000" / "meta" / "info.json").is_file()
    assert log.read_text().split() == ["0", "1", "2"]

    log.unlink()
    assert build(functools.partial(logged_records, log=str(log)), out, scale) == out.resolve()
    assert log.read_text().split() == ["2", "3", "4"]  # shard 0 was complete: not made again
    assert not (tmp_path / ".ds.shards").exists()
    assert [e["episode_index"] for e in read_episode_entries(out)] == list(range(5))
    in_process = write_dataset(fake_records(range(5)), tmp_path / "one", repo_id=REPO_ID, fps=FPS, build_command="x")
    assert data_files(in_process) == data_files(out)


def test_a_shard_from_another_build_is_not_reused(tmp_path):
    out, options = tmp_path / "ds", WriteOptions(REPO_ID, FPS, None, "robot", None)
    first = ShardPlan.make(out, 5, 2, options, "build A")
    first.prepare()
    (first.shard_root(0) / "meta").mkdir(parents=True)
    assert ShardPlan.make(out, 5, 2, options, "build A").key == first.key
    other = ShardPlan.make(out, 5, 2, options, "build B")
    other.prepare()
    assert not first.shard_root(0).exists()


def test_slurm_builds_write_valid_sbatch_scripts_and_submit_nothing_else(tmp_path, monkeypatch):
    submitted = []

    def fake_sbatch(contents, job_id_retriever, *args):
        submitted.append((contents, args))
        return str(100 + len(submitted))

    monkeypatch.setattr("datatrove.executor.slurm.launch_slurm_job", fake_sbatch)
    scale = ScaleOut(workers=2, shards=3, executor="slurm", partition="cpu", time="01:30:00", cpus=2)
    result = build(functools.partial(fake_records), tmp_path / "ds", scale)

    assert isinstance(result, SlurmSubmission) and result.shards == 3
    assert not (tmp_path / "ds").exists()  # the aggregate job publishes it, later
    write_script, aggregate_script = (p.read_text() for p in result.scripts)
    for script in (write_script, aggregate_script):
        assert subprocess.run(["bash", "-n"], check=False, input=script, text=True).returncode == 0
        assert "#SBATCH --partition=cpu" in script and "#SBATCH --time=01:30:00" in script
        assert "launch_pickled_pipeline" in script and "MUJOCO_GL=" in script
    assert "#SBATCH --array=0-2%2" in write_script and "#SBATCH --cpus-per-task=2" in write_script
    assert "#SBATCH --array=0-0" in aggregate_script
    # the shard job first, then the aggregate, which waits for it
    shard_job = next(i for i, (contents, _) in enumerate(submitted, start=101) if contents == write_script)
    aggregate_args = next(args for contents, args in submitted if contents == aggregate_script)
    assert f"--dependency=afterok:{shard_job}" in aggregate_args and result.shard_job == str(shard_job)
    # each job runs the pickled pipeline datatrove left beside its script
    pipeline = dill.loads((result.scripts[0].parent / "executor.pik").read_bytes()).pipeline
    assert isinstance(pipeline[0], WriteShard) and pipeline[0].plan.ranges == (range(0, 2), range(2, 3), range(3, 5))
