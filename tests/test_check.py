"""``lerobot-lang check``: a fresh sim dataset passes; each kind of corruption fails, naming file and field."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from conftest import run_cli

from lerobot_lang.check import check_dataset
from lerobot_lang.cli import main
from lerobot_lang.language.catalog import CATALOG_VERSION

DATA_FILE = "data/chunk-000/file-000.parquet"
EPISODES_META = "meta/episodes/chunk-000/file-000.parquet"
VIDEO_FILE = "videos/observation.images.top/chunk-000/file-000.mp4"
SIDECAR = "meta/lerobot_lang/episodes.jsonl"


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    """Two scripted-expert pick episodes at 32x32, built once by the real CLI."""
    out = tmp_path_factory.mktemp("check") / "pick"
    argv = ["build", "sim", "--task", "pick", "--episodes", "2", "--seed", "0", "--out", str(out), "--camera-size", "32x32"]
    assert main(argv) == 0
    return out


@pytest.fixture
def copy(dataset, tmp_path) -> Path:
    """A copy of the dataset to corrupt."""
    return Path(shutil.copytree(dataset, tmp_path / "copy"))


def rewrite_column(path: Path, name: str, transform) -> None:
    """Replace column ``name`` of the parquet at ``path`` by ``transform(column)``."""
    table = pq.read_table(path)
    index = table.column_names.index(name)
    pq.write_table(table.set_column(index, name, transform(table.column(name))), path)


def with_value(column: pa.ChunkedArray, flat_index: int, value: float, dtype=np.float32) -> pa.Array:
    """The fixed-size-list float column with one value replaced (and the dtype changed, if asked)."""
    array = column.combine_chunks()
    values = array.flatten().to_numpy().astype(dtype)
    values[flat_index] = value
    return pa.FixedSizeListArray.from_arrays(pa.array(values), array.type.list_size)


def check_json(root: Path, capsys) -> tuple[int, dict]:
    code, out, _ = run_cli(["check", "--root", root, "--json"], capsys)
    return code, json.loads(out)


def errors_of(report: dict, check: str) -> list[dict]:
    return [f for f in report["findings"] if f["severity"] == "error" and f["check"] == check]


def test_fresh_dataset_passes(dataset, capsys):
    code, out, _ = run_cli(["check", "--root", dataset], capsys)
    assert code == 0 and "PASSED" in out
    code, report = check_json(dataset, capsys)
    assert code == 0 and report["ok"] and report["episodes"] == 2
    assert report["checks_run"] == ["metadata", "schema", "episodes", "values", "language", "videos", "task_spec"]
    assert not [f for f in report["findings"] if f["severity"] != "note"]


def test_library_report(dataset):
    report = check_dataset(dataset, progress=False)
    assert report.ok and report.repo_id == "local/pick" and report.frames > 0
    assert json.loads(report.to_json())["ok"] is True and "PASSED" in report.summary()


def corrupt_nan_action(root: Path) -> None:
    rewrite_column(root / DATA_FILE, "action", lambda c: with_value(c, 5 * 7 + 2, np.nan))


def corrupt_dtype(root: Path) -> None:
    """The same action values, stored as float64."""
    rewrite_column(root / DATA_FILE, "action", lambda c: with_value(c, 0, c.combine_chunks()[0][0].as_py(), np.float64))


def corrupt_out_of_stats(root: Path) -> None:
    rewrite_column(root / DATA_FILE, "observation.state", lambda c: with_value(c, 3 * 7 + 1, 50.0))


def corrupt_episode_length(root: Path) -> None:
    rewrite_column(root / EPISODES_META, "length", lambda c: pa.array(np.asarray(c) + np.array([0, 1])))


def corrupt_video(root: Path) -> None:
    video = root / VIDEO_FILE
    video.write_bytes(video.read_bytes()[: video.stat().st_size // 3])


def corrupt_language_style(root: Path) -> None:
    def bad_style(column):
        rows = column.to_pylist()
        for frame in rows:
            frame[0]["style"] = "bogus"
        return pa.array(rows)

    rewrite_column(root / DATA_FILE, "language_persistent", bad_style)


def corrupt_task_spec(root: Path) -> None:
    entries = [json.loads(line) for line in (root / SIDECAR).read_text().splitlines()]
    spec = entries[0]["spec"]
    spec["target_index"] = next(i for i, o in enumerate(spec["scene"]) if i != spec["target_index"])
    (root / SIDECAR).write_text("".join(json.dumps(e) + "\n" for e in entries))


@pytest.mark.parametrize(
    ("corrupt", "check", "file", "field", "message"),
    [
        (corrupt_nan_action, "values", DATA_FILE, "action", "NaN or inf at frame 5"),
        (corrupt_dtype, "schema", DATA_FILE, "action", "dtype is double in the parquet, meta/info.json says float32"),
        (corrupt_out_of_stats, "values", DATA_FILE, "observation.state", "value 50 (flat dimension 1) at frame 3"),
        (corrupt_episode_length, "episodes", EPISODES_META, "length", "frames, data/chunk-000/file-000.parquet has"),
        (corrupt_video, "videos", VIDEO_FILE, "observation.images.top", "does not decode"),
        (corrupt_language_style, "language", DATA_FILE, "language_persistent", "non-persistent style 'bogus'"),
        (corrupt_task_spec, "task_spec", SIDECAR, "task", "the spec says"),
    ],
)
def test_corruption_fails_and_names_file_and_field(corrupt, check, file, field, message, copy, capsys):
    corrupt(copy)
    code, report = check_json(copy, capsys)
    assert code == 1 and not report["ok"]
    found = errors_of(report, check)
    assert any(f["file"] == file and f["field"] == field and message in f["message"] for f in found), found
    code, out, _ = run_cli(["check", "--root", copy], capsys)
    assert code == 1 and "FAILED" in out and f"{file}: {field}" in out


def test_language_goes_through_lerobots_validator(copy, capsys):
    corrupt_language_style(copy)
    _, report = check_json(copy, capsys)
    assert any("StagingValidator: ep=0" in f["message"] and "unknown style 'bogus'" in f["message"]
               for f in errors_of(report, "language"))


def test_persistent_rows_must_be_the_same_on_every_frame(copy, capsys):
    def change_one_frame(column):
        rows = column.to_pylist()
        rows[3][0]["content"] = "something else"
        return pa.array(rows)

    rewrite_column(copy / DATA_FILE, "language_persistent", change_one_frame)
    code, report = check_json(copy, capsys)
    assert code == 1 and any(f["episode"] == 0 and "differ between frames" in f["message"]
                             for f in errors_of(report, "language"))


def drop_feature(root: Path, key: str) -> None:
    """Remove feature ``key`` from the data, info.json and stats.json (as if it had never been written)."""
    table = pq.read_table(root / DATA_FILE)
    pq.write_table(table.drop_columns([key]), root / DATA_FILE)
    for name in ("info.json", "stats.json"):
        path = root / "meta" / name
        content = json.loads(path.read_text())
        (content["features"] if name == "info.json" else content).pop(key)
        path.write_text(json.dumps(content, indent=4))


def test_without_sidecar_the_task_spec_check_is_skipped(copy, capsys):
    """Any LeRobot dataset: no sidecar and no episode_uid column of ours."""
    (copy / SIDECAR).unlink()
    drop_feature(copy, "episode_uid")
    code, report = check_json(copy, capsys)
    assert code == 0
    assert any(f["check"] == "task_spec" and f["severity"] == "note" and "skipped" in f["message"]
               for f in report["findings"])


def test_a_copy_that_lost_its_sidecar_fails_naming_repair(copy, capsys):
    """What lerobot-edit-dataset leaves: our episode_uid column, no sidecar."""
    shutil.rmtree(copy / "meta/lerobot_lang")
    code, report = check_json(copy, capsys)
    (error,) = errors_of(report, "task_spec")
    assert code == 1 and "lerobot-lang repair --root" in error["message"] and "episode_uid" in error["message"]


def test_a_stale_sidecar_fails_naming_repair(copy, capsys):
    """Entries that belong to other episodes (e.g. after lerobot-edit-dataset renumbered them)."""
    entries = [json.loads(line) for line in (copy / SIDECAR).read_text().splitlines()]
    entries[0]["uid"], entries[1]["uid"] = entries[1]["uid"], entries[0]["uid"]
    (copy / SIDECAR).write_text("".join(json.dumps(e) + "\n" for e in entries))
    code, report = check_json(copy, capsys)
    errors = errors_of(report, "task_spec")
    assert code == 1 and [e["episode"] for e in errors] == [0, 1]
    assert all(e["field"] == "uid" and "lerobot-lang repair" in e["message"] for e in errors)


def test_a_dataset_of_the_old_object_id_map_is_refused_in_one_line(copy, capsys):
    """Built before lerobot-lang used LP's map_bowls ids (no catalog_version recorded, i.e. version 1)."""
    build = json.loads((copy / "meta/lerobot_lang/build.json").read_text())
    assert build["catalog_version"] == CATALOG_VERSION == 2
    del build["catalog_version"]
    (copy / "meta/lerobot_lang/build.json").write_text(json.dumps(build))
    code, report = check_json(copy, capsys)
    (error,) = [f for f in report["findings"] if f["severity"] == "error"]
    assert code == 1 and (error["file"], error["field"]) == ("meta/lerobot_lang/build.json", "catalog_version")
    assert "map version 1" in error["message"] and "rebuild it" in error["message"]


def test_a_feature_without_statistics_fails(copy, capsys):
    stats = json.loads((copy / "meta/stats.json").read_text())
    del stats["observation.images.top"]
    (copy / "meta/stats.json").write_text(json.dumps(stats))
    code, report = check_json(copy, capsys)
    assert code == 1 and [(e["file"], e["field"]) for e in errors_of(report, "metadata")] == [
        ("meta/stats.json", "observation.images.top")]


@pytest.mark.parametrize("make", [lambda p: None, lambda p: p.mkdir()])
def test_not_a_dataset_is_a_usage_error(make, tmp_path, capsys):
    make(tmp_path / "nothing")
    code, out, err = run_cli(["check", "--root", tmp_path / "nothing"], capsys)
    assert code == 2 and out == "" and err.count("\n") == 1 and str(tmp_path / "nothing") in err


def test_help_has_examples(capsys):
    code, out, _ = run_cli(["check", "--help"], capsys)
    assert code == 0 and "examples:" in out and "--json" in out


def test_interjection_events_need_their_speech_atom(tmp_path, capsys):
    """Event rows go through lerobot's validator too (fake episodes: a spec without a scene is only noted)."""
    from conftest import fake_episode

    from dataset_builders.sim import build_sim
    from lerobot_lang.tasks import Protocol

    root = build_sim("pick", 2, 0, tmp_path / "ds", protocol=Protocol(interjection=True), episode_source=fake_episode,
                     camera_size=(16, 16)).out
    code, report = check_json(root, capsys)
    assert code == 0 and any("no scene" in f["message"] for f in report["findings"] if f["severity"] == "note")

    def drop_speech(column):
        rows = column.to_pylist()
        return pa.array([[r for r in frame if r["style"] is not None] for frame in rows])

    rewrite_column(root / DATA_FILE, "language_events", drop_speech)
    code, report = check_json(root, capsys)
    assert code == 1 and any("has no paired speech atom" in f["message"] for f in errors_of(report, "language"))


def test_checks_subset_runs_only_those_families(copy, capsys):
    corrupt_nan_action(copy)  # a values error: not seen when only schema runs
    code, out, _ = run_cli(["check", "--root", copy, "--json", "--checks", "schema, episodes"], capsys)
    report = json.loads(out)
    assert code == 0 and report["ok"] and report["checks_run"] == ["metadata", "schema", "episodes"]
    assert {f["check"] for f in report["findings"]} <= {"metadata", "schema", "episodes"}
    code, out, _ = run_cli(["check", "--root", copy, "--checks", "values"], capsys)
    assert code == 1 and "checks: metadata, values\n" in out and "NaN or inf" in out
    report = check_dataset(copy, progress=False, checks=["task_spec", "metadata"])
    assert report.ok and report.checks_run == ["metadata", "task_spec"]


def test_checks_with_no_videos_notes_the_skip(dataset, capsys):
    code, out, _ = run_cli(["check", "--root", dataset, "--json", "--checks", "videos", "--no-videos"], capsys)
    report = json.loads(out)
    assert code == 0 and report["checks_run"] == ["metadata"]
    videos = [f["message"] for f in report["findings"] if f["check"] == "videos"]
    assert videos == ["skipped (videos=False / --no-videos)"]


@pytest.mark.parametrize("checks", ["schema,bogus", ",", "Values"])
def test_unknown_check_is_a_usage_error(checks, dataset, capsys):
    code, out, err = run_cli(["check", "--root", dataset, "--checks", checks], capsys)
    assert code == 2 and out == "" and err.count("\n") == 1 and "--checks" in err
    assert "metadata, schema, episodes, values, language, videos, task_spec" in err


def test_errors_are_lerobot_lang_errors(dataset, tmp_path):
    from lerobot_lang.check import (
        CheckInputError,
        CheckReport,
        DatasetCheckFailed,
        Finding,
    )
    from lerobot_lang.errors import EXIT_FAILED, Failure, InputError

    with pytest.raises(InputError):
        check_dataset(tmp_path / "nothing")
    with pytest.raises(CheckInputError, match="choose from metadata"):
        check_dataset(dataset, checks=["nope"])
    report = CheckReport(root=dataset, repo_id="local/pick", checks_run=["metadata"],
                         findings=[Finding("metadata", "error", "meta/info.json", "", "broken")])
    error = DatasetCheckFailed(report, tmp_path / "out")
    assert isinstance(error, Failure) and error.exit_code == EXIT_FAILED and error.report is report
    assert "\n" not in str(error) and "nothing was written" in str(error) and error.details == report.summary()
