"""lerobot's own edit tools on our datasets (issue 13, items 4 and 5).

On a fresh sim build, the LanguagePolicies conversion and an ASOR-augmented copy, lerobot 0.6.1's
``delete_episodes``, ``split``, ``merge`` and ``remove_feature`` succeed (the detections are 1-D);
``lerobot-lang check`` fails on each result (lerobot copies no sidecar) with a line naming
``lerobot-lang repair``, and passes after it; LanguagePolicies trains on one result of each operation.
Each operation runs once through the ``lerobot-edit-dataset`` CLI, the rest through lerobot's
``dataset_tools`` in-process. A dataset of the older 2-D layout gets one clear line from the check
and from lerobot-train.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from lerobot.datasets.dataset_tools import (
    delete_episodes,
    merge_datasets,
    remove_feature,
    split_dataset,
)
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.utils.feature_utils import dataset_to_policy_features

from lerobot_lang import sidecar, video_backend
from lerobot_lang.check import check_dataset
from lerobot_lang.cli import main
from lerobot_lang.repair import repair_sidecar

SAMPLE = Path("/work/shared/fixtures/languagepolicies_sample")
BIN = Path(sys.executable).parent
OPERATIONS = ("delete_episodes", "split", "merge", "remove_feature")
SOURCES = ("sim", "lp", "augmented")
REMOVED = {"sim": ["observation.images.top"], "lp": ["language_persistent", "language_events"],
           "augmented": ["observation.images.top_asor_da"]}
CLI_SOURCE = {"delete_episodes": "sim", "split": "lp", "merge": "augmented", "remove_feature": "sim"}
TRAINED_ON = {"delete_episodes": "sim", "split": "lp", "merge": "augmented", "remove_feature": "lp"}
OLD_LINE = "observation.objects is [6, 5]: this dataset was built by an older lerobot-lang (2-D detections)"

pytestmark = pytest.mark.skipif(not SAMPLE.is_dir(), reason=f"LP sample fixture missing: {SAMPLE}")
video_backend.install()  # lerobot's dataset_tools load datasets with the default (torchcodec probe) backend


class Job:
    """A command run in the background (lerobot's CLIs take ~10 s to start: they run side by side)."""

    def __init__(self, log: Path, *args):
        self.log = log
        with log.open("w") as out:
            self.process = subprocess.Popen([str(a) for a in args], stdout=out, stderr=subprocess.STDOUT, text=True)

    def wait(self) -> tuple[int, str]:
        return self.process.wait(timeout=400), self.log.read_text()

    def wait_ok(self) -> str:
        code, log = self.wait()
        assert code == 0, log[-3000:]
        return log


def load(root: Path) -> LeRobotDataset:
    return LeRobotDataset(sidecar.repo_id(root), root=root, video_backend="pyav")


# ---------------------------------------------------------------------------------------- datasets


@pytest.fixture(scope="module")
def sources(tmp_path_factory) -> dict[str, Path]:
    """A 3-episode sim build (32x32), the LP sample's 2 episodes, and the sim build with ASOR streams."""
    base = tmp_path_factory.mktemp("sources")
    roots = {name: base / name for name in SOURCES}
    assert main(["build", "sim", "--task", "pick", "--episodes", "3", "--seed", "0", "--camera-size", "32x32",
                 "--out", str(roots["sim"])]) == 0
    assert main(["build", "languagepolicies", "--src", str(SAMPLE), "--out", str(roots["lp"])]) == 0
    assert main(["augment", "asor-clutter", "--root", str(roots["sim"]), "--out", str(roots["augmented"]),
                 "--sprites", "sim", "--seed", "0"]) == 0
    return roots


def edit(operation: str, name: str, source: Path, out: Path) -> tuple[list[Path], list[Job]]:
    """Apply one of lerobot's edit operations to ``source``: the result folders (split: two) and, for
    the ``lerobot-edit-dataset`` run of the operation, its job (the folders exist when it is done)."""
    repo_id, jobs = sidecar.repo_id(source), []
    cli = [BIN / "lerobot-edit-dataset", "--operation.type", operation] if CLI_SOURCE[operation] == name else None
    out.parent.mkdir(parents=True, exist_ok=True)
    log = out.parent / f"{out.name}.log"
    if operation == "delete_episodes":
        if cli:
            jobs.append(Job(log, *cli, "--repo_id", repo_id, "--root", source, "--new_repo_id", "local/deleted",
                            "--new_root", out, "--operation.episode_indices", "[0]"))
        else:
            delete_episodes(load(source), [0], output_dir=out, repo_id="local/deleted")
        return [out], jobs
    if operation in ("split", "merge"):
        parts = {"a": [0], "b": list(range(1, load(source).num_episodes))}
        if operation == "split" and cli:
            jobs.append(Job(log, *cli, "--repo_id", repo_id, "--root", source, "--new_root", out,
                            "--operation.splits", json.dumps(parts)))
        else:
            split_dataset(load(source), parts, output_dir=out / "parts" if operation == "merge" else out)
        if operation == "split":
            return [out / "a", out / "b"], jobs
        roots = [out / "parts" / "b", out / "parts" / "a"]  # merged in the other order: every episode renumbered
        merged = out / "merged"
        if cli:
            jobs.append(Job(log, *cli, "--new_repo_id", "local/merged", "--new_root", merged,
                            "--operation.repo_ids", str([f"{repo_id}_b", f"{repo_id}_a"]),
                            "--operation.roots", str([str(r) for r in roots])))
        else:
            merge_datasets([LeRobotDataset(f"{repo_id}_{p}", root=r, video_backend="pyav") for p, r in zip("ba", roots, strict=True)],
                           "local/merged", output_dir=merged)
        return [merged], jobs
    if cli:
        jobs.append(Job(log, *cli, "--repo_id", repo_id, "--root", source, "--new_repo_id", "local/removed",
                        "--new_root", out, "--operation.feature_names", str(REMOVED[name])))
    else:
        remove_feature(load(source), REMOVED[name], output_dir=out, repo_id="local/removed")
    return [out], jobs


@pytest.fixture(scope="module")
def edited(sources, tmp_path_factory) -> dict[tuple[str, str], list[Path]]:
    """Every operation on every source; the CLI runs go on in the background while the rest runs in-process."""
    base = tmp_path_factory.mktemp("edited")
    results, jobs = {}, []
    for op in sorted(OPERATIONS, key=lambda op: op != "remove_feature"):  # start the sim CLI runs first
        for name in SOURCES:
            results[name, op], started = edit(op, name, sources[name], base / name / op)
            jobs += started
    for job in jobs:
        job.wait_ok()
    return results


def repaired(root: Path, source: Path) -> Path:
    """``root`` with its sidecar rebuilt from ``source`` (repair is idempotent)."""
    repair_sidecar(root, [source])
    return root


# ---------------------------------------------------------------------------------------- check + repair


@pytest.mark.parametrize("operation", OPERATIONS)
@pytest.mark.parametrize("name", SOURCES)
def test_edit_check_repair_check(name, operation, sources, edited, capsys):
    source = sources[name]
    for root in edited[name, operation]:
        before = check_dataset(root, progress=False, checks=["task_spec"])
        assert not before.ok and any("lerobot-lang repair" in f.message for f in before.errors), before.summary()
        code = main(["repair", "--root", str(root), "--from", str(source)])
        out = capsys.readouterr().out
        assert code == 0 and "repaired the sidecar" in out, out
        after = check_dataset(root, progress=False)
        assert after.ok, after.summary()
        # each episode's entry is its source entry, renumbered: same uid, spec and task as meta/episodes
        by_uid = {e["uid"]: e for e in sidecar.read_episode_entries(source)}
        dataset = load(root)
        for k, entry in enumerate(sidecar.read_episode_entries(root)):
            assert entry["episode_index"] == k
            assert {**by_uid[entry["uid"]], "episode_index": k} == entry
            assert dataset.meta.episodes[k]["tasks"] == [entry["task"]]
            for file in sidecar.entry_files(entry):
                assert sidecar.episode_file(root, file).read_bytes() == sidecar.episode_file(source, file).read_bytes()
        assert sidecar.read_build(root)["repairs"][-1]["sources"] == [str(source)]
        if name == "augmented":
            draws = {e["episode_index"]: e for e in sidecar.read_asor(source)["episodes"]}
            source_index = {e["uid"]: e["episode_index"] for e in sidecar.read_episode_entries(source)}
            for entry, draw in zip(sidecar.read_episode_entries(root), sidecar.read_asor(root)["episodes"], strict=True):
                assert draw == {**draws[source_index[entry["uid"]]], "episode_index": entry["episode_index"]}


def test_merge_renumbers_every_episode(sources, edited):
    root = repaired(edited["sim", "merge"][0], sources["sim"])
    uids = [e["uid"] for e in sidecar.read_episode_entries(sources["sim"])]
    assert [e["uid"] for e in sidecar.read_episode_entries(root)] == [*uids[1:], uids[0]]  # parts b, then a


def test_repair_twice_changes_nothing(sources, edited, capsys):
    root = repaired(edited["lp", "delete_episodes"][0], sources["lp"])
    before = {p: p.read_bytes() for p in sidecar.sidecar_dir(root).rglob("*") if p.is_file()}
    assert main(["repair", "--root", str(root)]) == 0  # its own sidecar is a source now
    assert "nothing to repair" in capsys.readouterr().out
    assert {p: p.read_bytes() for p in sidecar.sidecar_dir(root).rglob("*") if p.is_file()} == before


def test_repair_bad_input_is_one_line_and_writes_nothing(sources, tmp_path, capsys):
    root = edit("delete_episodes", "in-process", sources["sim"], tmp_path / "deleted")[0][0]
    capsys.readouterr()  # dataset_tools' progress bars
    cases = [([], "has no sidecar"), (["--from", sources["lp"]], "2 episode(s) of"), (["--from", tmp_path], "no sidecar")]
    for extra, message in cases:
        code = main(["repair", "--root", str(root), *map(str, extra)])
        err = capsys.readouterr().err
        assert code == 2 and message in err and len(err.strip().splitlines()) == 1, err
    assert not sidecar.has_sidecar(root) and not list(tmp_path.glob(".*partial-*"))


def test_the_uid_column_is_no_policy_input(sources):
    meta = load(sources["sim"]).meta
    assert meta.features[sidecar.EPISODE_UID_FEATURE]["dtype"] == "int64"
    assert sidecar.EPISODE_UID_FEATURE not in dataset_to_policy_features(meta.features)
    assert sidecar.read_build(sources["sim"])["format_version"] == sidecar.FORMAT_VERSION == 2
    uids = [e["uid"] for e in sidecar.read_episode_entries(sources["sim"])]
    assert len(set(uids)) == 3 and uids == [e["uid"] for e in sidecar.read_episode_entries(sources["augmented"])]


# ---------------------------------------------------------------------------------------- training


def lp_train(root: Path, out: Path) -> Job:
    """2 steps of unmodified lerobot-train with --policy.type=languagepolicies, in the background."""
    return Job(out.with_suffix(".log"), BIN / "lerobot-train", "--dataset.repo_id=local/edited",
               f"--dataset.root={root}", "--dataset.video_backend=pyav", "--policy.type=languagepolicies",
               "--policy.device=cpu", "--policy.push_to_hub=false", "--policy.max_length=64", "--steps=2",
               "--batch_size=2", "--num_workers=0", "--log_freq=1", "--save_checkpoint=false", f"--output_dir={out}")


@pytest.fixture(scope="module")
def trainings(sources, edited, old_dataset, tmp_path_factory) -> dict[str, tuple[int, str]]:
    """LP on one repaired result of each operation, and on the older dataset, all side by side."""
    base = tmp_path_factory.mktemp("train")
    roots = {op: repaired(edited[TRAINED_ON[op], op][-1], sources[TRAINED_ON[op]]) for op in OPERATIONS}
    jobs = {key: lp_train(root, base / key) for key, root in {**roots, "old": old_dataset}.items()}
    return {key: job.wait() for key, job in jobs.items()}


@pytest.mark.parametrize("operation", OPERATIONS)
def test_languagepolicies_trains_on_the_result(operation, trainings):
    code, log = trainings[operation]
    assert code == 0, log[-3000:]
    assert "step:2" in log.replace(" ", "")


# ---------------------------------------------------------------------------------------- older datasets


@pytest.fixture(scope="module")
def old_dataset(tmp_path_factory) -> Path:
    """A dataset of lerobot-lang's first layout: 2-D observation.objects (6, 5), no episode uids."""
    root = tmp_path_factory.mktemp("old") / "ds"
    names = ["j1", "j2", "j3", "j4", "j5", "j6", "gripper"]
    features = {"observation.state": {"dtype": "float32", "shape": (7,), "names": names},
                "action": {"dtype": "float32", "shape": (7,), "names": names},
                "observation.objects": {"dtype": "float32", "shape": (6, 5),
                                        "names": ["class_id", "ymin", "xmin", "ymax", "xmax"]}}
    dataset = LeRobotDataset.create("local/old", fps=20, features=features, root=root, use_videos=False)
    rng = np.random.default_rng(0)
    for _ in range(6):
        dataset.add_frame({"observation.state": rng.random(7, dtype=np.float32),
                           "action": rng.random(7, dtype=np.float32),
                           "observation.objects": np.zeros((6, 5), np.float32), "task": "pick up the red cup"})
    dataset.save_episode()
    dataset.finalize()
    sidecar.write_build(root, {"command": "lerobot-lang build sim ...", "builder": "sim", "repo_id": "local/old"})
    sidecar.write_episode_entries(root, [{"episode_index": 0, "length": 6, "task": "pick up the red cup", "spec": {},
                                          "success": True, "task_aug": [], "subtasks": [], "interjections": [],
                                          "info": {}}])
    return root


def test_check_names_an_older_dataset_in_one_error(old_dataset):
    report = check_dataset(old_dataset, progress=False)
    assert [f.message.split(": rebuild")[0] for f in report.errors] == [
        "built by an older lerobot-lang (observation.objects is float32[6, 5])"], report.summary()
    assert sidecar.format_version(old_dataset) == 1


def test_training_on_an_older_dataset_stops_with_one_line(old_dataset, trainings, capsys):
    code, log = trainings["old"]
    lines = [line for line in log.splitlines() if line.strip()]
    assert code != 0 and OLD_LINE in lines[-1], log[-3000:]
    assert main(["repair", "--root", str(old_dataset)]) == 2
    assert "no 'episode_uid' column" in capsys.readouterr().err
