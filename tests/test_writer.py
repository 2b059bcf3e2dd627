"""The shared dataset writer: round trip through LeRobotDataset, determinism, lerobot tools, shards."""

from __future__ import annotations

import functools
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import fake_records
from lerobot.datasets.language_render import active_at
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from dataset_builders.scaleout import ScaleOut
from dataset_builders.shards import write_sharded
from dataset_builders.writer import (
    OBJECT_FIELDS,
    STATE_NAMES,
    write_dataset,
)
from lerobot_lang.sidecar import (
    EPISODE_UID_FEATURE,
    FORMAT_VERSION,
    read_build,
    read_episode_entries,
)

FPS = 20
REPO_ID = "local/x"
BIN = Path(sys.executable).parent


def build(out: Path, records, **kwargs) -> Path:
    return write_dataset(records, out, repo_id=REPO_ID, fps=FPS, build_command="pytest build", **kwargs)


def data_files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted((root / "data").rglob("*.parquet"))}


def leftovers(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if ".partial-" in p.name)


@pytest.fixture(scope="module")
def records():
    """Three fake episodes; episode 0 has an interjection."""
    return list(fake_records(range(3), interjection_every=3))


@pytest.fixture(scope="module")
def dataset_root(records, tmp_path_factory) -> Path:
    return build(tmp_path_factory.mktemp("round_trip") / "ds", records)


def test_round_trip_features_and_frames(records, dataset_root):
    ds = LeRobotDataset(REPO_ID, root=dataset_root, video_backend="pyav")
    assert ds.num_episodes == 3 and len(ds) == sum(r.length for r in records)
    features = ds.meta.features
    assert features["observation.state"] == {"dtype": "float32", "shape": (7,), "names": STATE_NAMES}
    assert features["action"] == {"dtype": "float32", "shape": (7,), "names": STATE_NAMES}
    assert features["observation.objects"] == {"dtype": "float32", "shape": (30,), "names": OBJECT_FIELDS}
    assert OBJECT_FIELDS[:6] == ["row0.class_id", "row0.ymin", "row0.xmin", "row0.ymax", "row0.xmax", "row1.class_id"]
    assert features["observation.images.top"]["dtype"] == "video"
    assert features["observation.images.top"]["shape"] == (16, 16, 3)
    assert ds.meta.robot_type == "ur5_lang_tabletop" and ds.meta.has_language_columns

    second = records[1]
    item = ds[records[0].length + 4]  # frame 4 of episode 1
    assert item["episode_index"] == 1 and item["task"] == second.task
    np.testing.assert_array_equal(item["observation.state"].numpy(), second.frames["observation.state"][4])
    np.testing.assert_array_equal(item["observation.objects"].numpy(), second.frames["observation.objects"][4])
    assert item["observation.images.top"].shape == (3, 16, 16)


def test_round_trip_language_columns(records, dataset_root):
    ds = LeRobotDataset(REPO_ID, root=dataset_root, video_backend="pyav")
    first = records[0]
    persistent = ds[0]["language_persistent"]
    task_aug = [row["content"] for row in persistent if row["style"] == "task_aug"]
    assert task_aug == [first.task, *first.task_aug] and len(task_aug) >= 5
    assert all(row["role"] == "user" for row in persistent if row["style"] == "task_aug")
    subtasks = [(row["content"], row["timestamp"]) for row in persistent if row["style"] == "subtask"]
    assert subtasks == [(s.text, pytest.approx(s.start / FPS)) for s in first.subtasks]
    later = first.subtasks[1].start
    assert active_at(later / FPS, persistent=persistent, style="subtask")["content"] == first.subtasks[1].text

    (interjection,) = first.interjections
    fired = ds[interjection.frame]["language_events"]
    assert [(r["style"], r["role"], r["content"]) for r in fired][-1] == ("interjection", "user", interjection.text)
    assert any(r["style"] is None and r["tool_calls"] for r in fired)  # the paired "say" speech atom
    assert ds[interjection.frame + 1]["language_events"] == []
    assert ds[first.length]["language_events"] == []  # episode 1 has no interjection


def test_a_frames_task_is_the_instruction_in_force_there(records, dataset_root):
    """lerobot's per-frame task follows the counter-order: the task before it, its text from its frame on."""
    ds = LeRobotDataset(REPO_ID, root=dataset_root, video_backend="pyav")
    first = records[0]
    (interjection,) = first.interjections
    assert interjection.text != first.task
    assert ds[interjection.frame - 1]["task"] == first.task
    assert ds[interjection.frame]["task"] == ds[first.length - 1]["task"] == interjection.text
    assert ds[first.length]["task"] == records[1].task  # the next episode starts on its own task
    assert sorted(ds.meta.episodes[0]["tasks"]) == sorted([first.task, interjection.text])  # lerobot keeps no order
    # task indices in frame order, whatever the hash seed (lerobot's own registration goes by a set)
    assert ds[interjection.frame - 1]["task_index"] + 1 == ds[interjection.frame]["task_index"]


def test_task_spec_sidecar(records, dataset_root):
    entries = read_episode_entries(dataset_root)
    assert [e["episode_index"] for e in entries] == [0, 1, 2]
    for entry, record in zip(entries, records, strict=True):
        assert (entry["spec"], entry["task"], entry["success"]) == (record.spec, record.task, record.success)
        assert entry["length"] == record.length and entry["info"] == record.info
    build_info = read_build(dataset_root)
    assert build_info["command"] == "pytest build" and build_info["total_episodes"] == 3
    assert build_info["format_version"] == FORMAT_VERSION == 2
    # every frame carries its episode's uid, which its entry records (lerobot's tools keep the column)
    ds = LeRobotDataset(REPO_ID, root=dataset_root, video_backend="pyav")
    frames = ds.hf_dataset.with_format(None).select_columns(["episode_index", EPISODE_UID_FEATURE])
    uids = {(row["episode_index"], int(np.ravel(row[EPISODE_UID_FEATURE])[0])) for row in frames}
    assert sorted(uids) == [(e["episode_index"], e["uid"]) for e in entries] and len({u for _, u in uids}) == 3
    assert build_info["versions"]["lerobot"].startswith("0.6")


def test_same_records_give_identical_parquet(records, dataset_root, tmp_path):
    again = build(tmp_path / "again", records)
    assert data_files(again) == data_files(dataset_root)
    assert read_episode_entries(again) == read_episode_entries(dataset_root)


def run_tool(name: str, *args) -> subprocess.CompletedProcess:
    return subprocess.run([BIN / name, *map(str, args)], capture_output=True, text=True, timeout=120, check=False)


def viz_args(repo_id: str, root: Path, output_dir: Path) -> list:
    return ["--repo-id", repo_id, "--root", root, "--episode-index", 0, "--save", 1, "--output-dir", output_dir]


def test_lerobot_edit_dataset_info_reads_the_output(dataset_root):
    info = run_tool("lerobot-edit-dataset", "--repo_id", REPO_ID, "--root", dataset_root, "--operation.type", "info")
    assert info.returncode == 0, info.stderr[-2000:]


@pytest.mark.xfail(
    strict=True,
    reason="lerobot 0.6.1's lerobot-dataset-viz batches with torch's default_collate, which cannot collate "
    "the language columns (None fields, ragged event lists): it fails on any language-annotated dataset",
)
def test_lerobot_dataset_viz_with_language_columns(dataset_root, tmp_path):
    viz = run_tool("lerobot-dataset-viz", *viz_args(REPO_ID, dataset_root, tmp_path), "--num-workers", 0)
    assert viz.returncode == 0, viz.stderr[-2000:]


def test_lerobot_dataset_viz_after_removing_language_columns(dataset_root, tmp_path):
    """The stock-tools workaround: a copy without the language columns visualises fine."""
    copy = tmp_path / "no_language"
    removed = run_tool(
        "lerobot-edit-dataset", "--repo_id", REPO_ID, "--root", dataset_root, "--new_repo_id", "local/y",
        "--new_root", copy, "--operation.type", "remove_feature",
        "--operation.feature_names", "['language_persistent', 'language_events']",
    )  # fmt: skip
    assert removed.returncode == 0, removed.stderr[-2000:]
    viz = run_tool("lerobot-dataset-viz", *viz_args("local/y", copy, tmp_path / "rrd"), "--num-workers", 0)
    assert viz.returncode == 0, viz.stderr[-2000:]
    assert list((tmp_path / "rrd").glob("*.rrd"))


def test_sharded_build_merges_all_episodes(tmp_path):
    make_records = functools.partial(fake_records, interjection_every=2)
    out = write_sharded(
        make_records, 5, tmp_path / "sharded", scale=ScaleOut(workers=2), repo_id=REPO_ID, fps=FPS, build_command="pytest shards"
    )
    expected = list(make_records(range(5)))
    ds = LeRobotDataset(REPO_ID, root=out, video_backend="pyav")
    assert ds.num_episodes == 5 and len(ds) == sum(r.length for r in expected)
    entries = read_episode_entries(out)
    assert [e["episode_index"] for e in entries] == list(range(5))
    assert [e["spec"] for e in entries] == [r.spec for r in expected]
    start = sum(r.length for r in expected[:4])  # first frame of episode 4, written by the second shard
    item = ds[start]
    assert item["episode_index"] == 4 and item["task"] == expected[4].task
    np.testing.assert_array_equal(item["action"].numpy(), expected[4].frames["action"][0])
    assert [r["content"] for r in item["language_persistent"] if r["style"] == "task_aug"][1:] == expected[4].task_aug
    fired = ds[start + expected[4].interjections[0].frame]["language_events"]
    assert any(r["style"] == "interjection" for r in fired)
    assert leftovers(tmp_path) == []
    assert data_files(build(tmp_path / "in_process", expected)) == data_files(out)


def test_existing_output_needs_overwrite(records, tmp_path):
    out = build(tmp_path / "ds", records[:1])
    with pytest.raises(FileExistsError, match=str(out)):
        build(out, records[1:])
    build(out, records[1:], overwrite=True)
    assert [e["task"] for e in read_episode_entries(out)] == [r.task for r in records[1:]]
    assert leftovers(tmp_path) == []


def test_next_build_restores_a_dataset_a_dead_build_had_moved_aside(records, tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True, check=False)
    previous = build(tmp_path / f".ds.partial-{int(dead.stdout)}" / "previous", records[:1])
    with pytest.raises(FileExistsError, match="already exists"):
        build(tmp_path / "ds", records[1:])
    assert read_episode_entries(tmp_path / "ds")[0]["task"] == records[0].task
    assert not previous.exists() and leftovers(tmp_path) == []


def test_failed_build_leaves_nothing(records, tmp_path):
    def broken_records():
        yield records[0]
        raise RuntimeError("source broke")

    with pytest.raises(RuntimeError, match="source broke"):
        build(tmp_path / "ds", broken_records())
    assert [p.name for p in tmp_path.iterdir() if p.name != "env"] == []


def test_bad_record_is_named(records, tmp_path):
    bad = fake_records([7])
    record = next(bad)
    record.frames["action"] = record.frames["action"].astype(np.float64)
    with pytest.raises(ValueError, match=r"episode 1 .*action is float64"):
        build(tmp_path / "ds", [records[0], record])
    assert not (tmp_path / "ds").exists()


def test_every_build_is_checked_and_a_failed_check_publishes_nothing(records, dataset_root, tmp_path, monkeypatch):
    import lerobot_lang.check as check
    from lerobot_lang.check import DatasetCheckFailed, check_dataset, runner

    checked = []

    def spy(root, **kwargs):
        checked.append(Path(root))
        return check_dataset(root, **kwargs)

    monkeypatch.setattr(runner, "check_dataset", spy)
    out = build(tmp_path / "checked", records)
    assert len(checked) == 1 and checked[0] != out and ".partial" in str(checked[0])  # the staged copy

    def failing(root, **kwargs):
        report = check_dataset(root, **kwargs)
        report.findings.append(check.Finding("values", "error", "data/chunk-000/file-000.parquet", "action", "test"))
        return report

    monkeypatch.setattr(runner, "check_dataset", failing)
    before = data_files(dataset_root)
    with pytest.raises(DatasetCheckFailed, match="nothing was written"):
        build(dataset_root, records, overwrite=True)
    assert data_files(dataset_root) == before and not leftovers(dataset_root.parent)


@pytest.mark.parametrize("image_storage", ["video", "png"])
def test_skipping_lerobots_no_op_per_episode_work_changes_no_byte(records, tmp_path, monkeypatch, image_storage):
    """The writer skips lerobot's no-op image embedding, datasets' episode fingerprint and the per-frame
    task lookup while it writes (issue 17); the result is lerobot's, byte for byte, and lerobot's own
    functions are back afterwards."""
    import contextlib

    from datasets import arrow_dataset
    from lerobot.datasets import dataset_writer

    from dataset_builders import writer

    before = (dataset_writer.embed_images, arrow_dataset.generate_fingerprint)
    ours = build(tmp_path / "ours", records[:2], image_storage=image_storage)
    assert (dataset_writer.embed_images, arrow_dataset.generate_fingerprint) == before
    monkeypatch.setattr(writer, "_lerobot_writer_fast_paths", lambda dataset: contextlib.nullcontext())
    lerobots = build(tmp_path / "lerobots", records[:2], image_storage=image_storage)
    assert data_files(ours) == data_files(lerobots)


def test_merging_png_builds_skips_lerobots_no_op_embedding_and_changes_no_byte(records, tmp_path, monkeypatch):
    """``merge_datasets`` (sharded builds, DAgger's rounds) skips lerobot's row-by-row image embedding
    when every frame already holds its bytes; the merged data is lerobot's, byte for byte, lerobot's
    own function is back afterwards, and a frame stored by path is still embedded."""
    import contextlib

    import datasets
    from lerobot.datasets import io_utils

    from dataset_builders import writer
    from lerobot_lang.image_embedding import images_embedded

    roots = [build(tmp_path / f"part{i}", records[i : i + 1], image_storage="png") for i in range(2)]
    embedded = []
    lerobots_embed = io_utils.embed_images
    monkeypatch.setattr(io_utils, "embed_images", lambda ds: embedded.append(len(ds)) or lerobots_embed(ds))
    counting = io_utils.embed_images
    writer.merge_datasets(roots, tmp_path / "ours", REPO_ID)
    assert embedded == [] and io_utils.embed_images is counting
    monkeypatch.setattr(writer, "skip_no_op_image_embedding", contextlib.nullcontext)
    writer.merge_datasets(roots, tmp_path / "lerobots", REPO_ID)
    assert embedded and data_files(tmp_path / "ours") == data_files(tmp_path / "lerobots")

    image = {"observation.images.front": datasets.Image(), "x": datasets.Value("int32")}
    by_bytes = datasets.Dataset.from_dict({"observation.images.front": [{"bytes": b"\x89PNG", "path": None}], "x": [0]},
                                          features=datasets.Features(image))
    by_path = datasets.Dataset.from_dict({"observation.images.front": [{"bytes": None, "path": "a.png"}], "x": [0]},
                                         features=datasets.Features(image))
    assert images_embedded(by_bytes) and not images_embedded(by_path)
