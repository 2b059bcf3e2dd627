"""`lerobot-lang bench table`: a seed comparison from one config: parsing, intervals, ordering, a tiny end-to-end run."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from lerobot_lang.bench_tables import (
    cell,
    dataset_folder,
    drop_earlier_checkpoints,
    last_checkpoint,
    load_table,
    markdown,
    ordering,
    trained_checkpoint,
)
from lerobot_lang.errors import InputError
from lerobot_lang.metrics import difference_interval, wilson_interval

REPO = Path(__file__).resolve().parents[1]
CLI = Path(sys.executable).parent / "lerobot-lang"
TINY = """
name: tiny
title: "a tiny table"
task: pick
episodes: 1
eval_args: [--env.observation_height=32, --env.observation_width=32, --env.episode_length=12]
datasets:
  pick_2: {task: pick, episodes: 2, seed: 0, camera_size: 32x32}
policies:
  lp: {label: LP, config: configs/train/lp_tabletop_pick.yaml, dataset: pick_2, steps: 2, args: [--batch_size=2, --policy.mc_samples=2]}
columns:
  push: push
metrics: [success, recovered, nDTW]
paper:
  lp: {push: 0.57}
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "table.yaml"
    path.write_text(text)
    return path


def test_every_shipped_table_config_loads_and_names_existing_train_configs():
    tables = sorted(p for p in (REPO / "configs" / "eval").glob("*.yaml") if p.name != "lp_tabletop_pick.yaml")
    assert {p.stem for p in tables} == {"asor_table_5_1", "tfa_push_recovery", "deb_fcvn_lp", "rvlnbert_vs_lp",
                                        "a2c_finetune", "ers_table_3_1", "tfa_training_scenes", "deb_fcvn_lp_2000",
                                        "asor_table_5_1_keypoints", "tfa_push_recovery_keypoints", "ers_table_3_1_seed_features"}
    for path in tables:
        spec = load_table(path)
        for recipe in spec.policies.values():
            assert recipe.config is None or (REPO / recipe.config).is_file(), (path, recipe.config)
        budgets = {r.minutes for r in spec.policies.values() if r.a2c is None and r.steps is None and r.checkpoint is None}
        assert budgets <= {45.0}, (path, budgets)  # issue 16: the same budget for every row, <= 45 CPU-minutes
    counter = load_table(REPO / "configs" / "eval" / "rvlnbert_vs_lp.yaml").policies["rvlnbert_counter"]
    assert counter.steps == 14_400  # the updates the plain rvlnbert row made in its 45 minutes (RESULTS.md)


@pytest.mark.parametrize(("text", "message"), [
    ("name: x\npolicies: {}\ncolumns: {a: benign}\n", "field 'policies' must be a non-empty mapping"),
    (TINY.replace("push: push", "push: storm"), "field 'columns.push' must be a bench protocol"),
    (TINY.replace("steps: 2", "steps: -1"), "field 'policies.lp.steps' must be a positive integer"),
    (TINY.replace("steps: 2,", "steps: 2, minutes: 3,"), "needs exactly one of 'steps' or 'minutes'"),
    (TINY.replace("dataset: pick_2,", "dataset: pick_9,"), "field 'policies.lp.dataset' names no dataset"),
    (TINY.replace("metrics: [success", "metrics: [speed"), "field 'metrics' must list"),
    (TINY + "order: [lp, act]\n", "field 'order' names no policy"),
    (TINY + "colour: red\n", "unknown field(s) ['colour']"),
    ("a: [", "not valid YAML"),
    (TINY.replace("datasets:\n", "datasets:\n  both: {merge: [pick_2]}\n"), "'datasets.both.merge' must be a list of two"),
    (TINY.replace("datasets:\n", "datasets:\n  both: {merge: [pick_2, pick_9]}\n"), "'datasets.both.merge' names no other"),
    (TINY.replace("datasets:\n", "datasets:\n  a: {merge: [pick_2, b]}\n  b: {merge: [pick_2, a]}\n"), "a -> b -> a make a circle"),
])
def test_a_bad_table_config_names_the_file_and_field(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(InputError, match=r"table\.yaml") as error:
        load_table(path)
    assert message in str(error.value)


def test_recipes_share_a_build_only_when_they_are_the_same(tmp_path):
    one = load_table(write(tmp_path, TINY))
    assert dataset_folder(one, "pick_2") == dataset_folder(load_table(write(tmp_path, TINY.replace(
        "camera_size: 32x32}", "camera_size: 32x32, workers: 2}"))), "pick_2")  # workers do not change the data
    assert dataset_folder(one, "pick_2") != dataset_folder(load_table(write(tmp_path, TINY.replace(
        "seed: 0", "seed: 1"))), "pick_2")


def test_a_merged_dataset_holds_its_sources_episodes_and_task_specs(tmp_path):
    """A counter-order set merged into the benign one (issue 16: rvlnbert trained for counter-orders):
    lerobot's merge, our sidecar repaired, published only when complete."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_lang.sidecar import read_episode_entries

    text = TINY.replace("datasets:\n", "datasets:\n  counter_1: {task: pick, episodes: 1, seed: 5, camera_size: 32x32, "
                                        "protocol: interjection}\n  both: {merge: [pick_2, counter_1]}\n")
    config = write(tmp_path, text)
    spec = load_table(config)
    cmd = [str(CLI), "bench", "table", "--config", str(config), "--out", str(tmp_path / "tables" / "t"), "--datasets-only"]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=REPO, check=False)
    assert result.returncode == 0, result.stderr[-3000:]
    paths = {name: tmp_path / "tables" / "data" / dataset_folder(spec, name) for name in spec.datasets}
    assert all((path / "meta" / "info.json").is_file() for path in paths.values())
    assert f"both: {paths['both'].resolve()}" in result.stdout and not (tmp_path / "tables" / "t").exists()
    merged = LeRobotDataset("local/both", root=paths["both"], video_backend="pyav")
    assert merged.num_episodes == 3 and len(merged) == sum(
        LeRobotDataset(f"local/{n}", root=paths[n]).num_frames for n in ("pick_2", "counter_1"))
    entries = read_episode_entries(paths["both"])
    assert [bool(e["interjections"]) for e in entries] == [False, False, True]
    assert len(merged.meta.episodes[2]["tasks"]) == 2  # the counter-order episode's frames carry both commands
    assert not list((tmp_path / "tables" / "data").glob(".*partial*"))
    assert dataset_folder(spec, "both") != dataset_folder(load_table(write(tmp_path, text.replace("seed: 5", "seed: 6"))), "both")


def test_a_cell_carries_the_wilson_interval_and_recovery_counts_only_hit_episodes():
    table = {"episodes": 100, "success": 0.3, "recovered": 0.5, "disturbed": 0.2, "nDTW": 0.41}
    assert cell(table, "success") == {"value": 0.3, "n": 100, **dict(zip(("low", "high"), wilson_interval(30, 100),
                                                                         strict=True))}
    recovered = cell(table, "recovered")
    assert recovered["n"] == 20 and (recovered["low"], recovered["high"]) == wilson_interval(10, 20)
    assert cell(table, "nDTW") == {"value": 0.41}
    assert cell({**table, "disturbed": 0.0, "recovered": math.nan}, "recovered") == {"value": math.nan, "n": 0}
    low, high = wilson_interval(0, 10)
    assert low == 0.0 and 0.25 < high < 0.35  # not the normal approximation's empty [0, 0]


def test_the_ordering_verdict_needs_rising_estimates_and_apart_intervals(tmp_path):
    spec = load_table(write(tmp_path, TINY.replace("policies:\n", "policies:\n  lp0: {checkpoint: x}\n")
                            + "order: [lp0, lp]\n"))
    def cells(a, b):
        return {"lp0": {c: {"success": cell({"episodes": 100, "success": a}, "success")} for c in spec.columns},
                "lp": {c: {"success": cell({"episodes": 100, "success": b}, "success")} for c in spec.columns}}
    verdict = ordering(spec, cells(0.1, 0.6), "success")["push"]
    assert (verdict["rises"], verdict["separated"]) == (True, True) and verdict["steps"][0]["low"] > 0
    verdict = ordering(spec, cells(0.40, 0.45), "success")["push"]
    assert (verdict["rises"], verdict["separated"]) == (True, False)
    assert verdict["steps"][0]["low"] < 0.05 < verdict["steps"][0]["high"]  # the change +0.05 is not resolved
    assert ordering(spec, cells(0.5, 0.2), "success")["push"]["rises"] is False


def test_a_trained_row_keeps_only_its_last_checkpoint(tmp_path):
    checkpoints = tmp_path / "run" / "checkpoints"
    for step in ("000200", "000400", "000600"):
        (checkpoints / step / "pretrained_model").mkdir(parents=True)
        (checkpoints / step / "pretrained_model" / "config.json").write_text("{}")
    (checkpoints / "last").symlink_to("000600")
    drop_earlier_checkpoints(tmp_path / "run")
    assert sorted(p.name for p in checkpoints.iterdir()) == ["000600", "last"]
    assert last_checkpoint(tmp_path / "run") == checkpoints / "last" / "pretrained_model"


def test_a_row_killed_part_way_through_its_budget_is_not_taken_as_trained(tmp_path):
    run = tmp_path / "run"
    checkpoints = run / "checkpoints"
    for step in ("000200", "000400"):
        (checkpoints / step / "pretrained_model").mkdir(parents=True)
        (checkpoints / step / "pretrained_model" / "config.json").write_text("{}")
    (checkpoints / "last").symlink_to("000400")
    assert last_checkpoint(run) is not None and trained_checkpoint(run) is None  # saves every 200 steps, no mark
    (run / "trained").write_text("ended")
    assert trained_checkpoint(run) == checkpoints / "last" / "pretrained_model"
    (run / "trained").unlink()
    drop_earlier_checkpoints(run)  # a row trained before the mark existed: only its last save is left
    assert trained_checkpoint(run) == checkpoints / "last" / "pretrained_model"


def test_the_change_between_two_rates_has_newcombes_interval():
    # Newcombe (1998), Table II, example (a): 56/70 vs 48/80, method 10 gives 0.0524 to 0.3339
    d, low, high = difference_interval(48, 80, 56, 70)
    assert d == pytest.approx(0.2) and (low, high) == (pytest.approx(0.0524, abs=1e-4), pytest.approx(0.3339, abs=1e-4))


def test_a_tiny_table_builds_trains_scores_and_resumes(tmp_path):
    config = write(tmp_path, TINY)
    out = tmp_path / "tables" / "tiny"
    cmd = [str(CLI), "bench", "table", "--config", str(config), "--out", str(out)]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=REPO, check=False)
    assert result.returncode == 0, result.stderr[-3000:]
    report = json.loads((out / "table.json").read_text())
    push = report["cells"]["lp"]["push"]
    assert push["success"]["n"] == 1 and 0.0 <= push["success"]["low"] <= push["success"]["high"] <= 1.0
    assert push["recovered"]["n"] == push["disturbed_episodes"] <= 1
    assert (tmp_path / "tables" / "data").is_dir() and len(list((tmp_path / "tables" / "data").glob("pick_2-*"))) == 1
    table = (out / "table.md").read_text()
    assert table == markdown(report, load_table(config)) and "| LP | " in table and "0.57" in table
    # a second run (here one row of it, as on a second core) keeps the dataset, the checkpoint and the scored row
    stamp = (out / "eval" / "lp" / "results.json").stat().st_mtime
    again = subprocess.run([*cmd, "--rows", "lp"], capture_output=True, text=True, timeout=600, cwd=REPO, check=False)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "rows lp trained and scored" in again.stdout
    assert (out / "eval" / "lp" / "results.json").stat().st_mtime == stamp
    wrong = subprocess.run([*cmd, "--rows", "act"], capture_output=True, text=True, timeout=600, cwd=REPO, check=False)
    assert wrong.returncode == 2 and "--rows: ['act'] not in" in wrong.stderr
    # --scored-only: with a second row not run yet, the table holds the scored row and names the other
    (tmp_path / "two").mkdir()
    two = write(tmp_path / "two", TINY.replace("policies:\n", "policies:\n  lp2: {label: LP2, config: "
                                                 "configs/train/lp_tabletop_pick.yaml, dataset: pick_2, steps: 3}\n"))
    partial = subprocess.run([str(CLI), "bench", "table", "--config", str(two), "--out", str(out), "--scored-only"],
                             capture_output=True, text=True, timeout=600, cwd=REPO, check=False)
    assert partial.returncode == 0, partial.stderr[-3000:]
    assert "| LP | " in partial.stdout and "Not run yet" in partial.stdout and "lp2" in partial.stdout
    assert json.loads((out / "table.json").read_text())["not_run"] == ["lp2"] and not (out / "train" / "lp2").exists()
