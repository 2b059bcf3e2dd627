"""``lerobot-lang push``: check first, dry-run listing and card, and clean one-line failures offline.

Nothing here reaches a network. huggingface_hub reads HF_HUB_OFFLINE and HF_ENDPOINT when it is
first imported, which can happen before conftest sets them (in-process it was seen trying
huggingface.co), so :func:`no_hub` sets its constants directly; the subprocess test points the
endpoint at a closed local port (http://127.0.0.1:9: refused at once).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from conftest import run_cli
from huggingface_hub import HfApi
from huggingface_hub.utils._paths import DEFAULT_IGNORE_PATTERNS
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_lang import hub
from lerobot_lang.cli import main
from lerobot_lang.language.parser import tokenize
from lerobot_lang.sidecar import read_build, read_episode_entries

LEROBOT_LANG = Path(sys.executable).parent / "lerobot-lang"
SECRET = "hf_not_a_real_token_0123456789"


def tree(root: Path) -> dict[str, int]:
    return {p.relative_to(root).as_posix(): p.stat().st_size for p in sorted(root.rglob("*")) if p.is_file()}


def error_lines(err: str) -> list[str]:
    """stderr without the progress bar's redraws."""
    return [line for line in err.replace("\r", "\n").splitlines() if line.strip() and "decoding videos" not in line]


@pytest.fixture(autouse=True)
def no_hub(monkeypatch):
    """In-process huggingface_hub: offline, and its endpoint a closed local port."""
    from huggingface_hub import constants

    monkeypatch.setattr(constants, "HF_HUB_OFFLINE", True)
    monkeypatch.setattr(constants, "ENDPOINT", "http://127.0.0.1:9")


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("hub") / "pick"
    argv = ["build", "sim", "--task", "pick", "--episodes", "2", "--seed", "0", "--out", str(out), "--camera-size", "32x32"]
    assert main(argv) == 0
    return out


@pytest.fixture
def copy(dataset, tmp_path) -> Path:
    return Path(shutil.copytree(dataset, tmp_path / "copy"))


@pytest.fixture
def scratch_tmp(tmp_path, monkeypatch) -> Path:
    """An empty folder as the temp dir of this process, to see what is left there."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


def test_dry_run_lists_what_upload_folder_would_upload(copy, monkeypatch, capsys):
    for extra in ("images/observation.images.top/frame_0.png", ".git/HEAD", ".cache/huggingface/upload.lock", "notes.txt"):
        (copy / extra).parent.mkdir(parents=True, exist_ok=True)
        (copy / extra).write_text("x")
    monkeypatch.setenv("HF_TOKEN", SECRET)
    before = tree(copy)
    code, out, _ = run_cli(["push", "--root", copy, "--repo-id", "me/pick", "--dry-run", "--private"], capsys)
    assert code == 0 and tree(copy) == before and not (copy / "README.md").exists()
    listing = out.partition("---- README.md ----")[0].splitlines()
    listed = [line.split()[-1] for line in listing if line.startswith("  ") and line.split()[0][0].isdigit()]
    # what huggingface_hub's upload_folder prepares, with push_to_hub's ignore patterns
    operations = HfApi()._prepare_upload_folder_additions(copy, "", ignore_patterns=["images/", *DEFAULT_IGNORE_PATTERNS])
    assert listed == [op.path_in_repo for op in operations] == hub.upload_files(copy)
    assert "notes.txt" in listed and "meta/lerobot_lang/episodes.jsonl" in listed
    assert not [p for p in listed if p.startswith(("images/", ".git/", ".cache/"))]
    assert f"upload {len(listed)} files" in out and "datasets/me/pick (private, branch main)" in out
    assert "token: found" in out and SECRET not in out


def test_card_has_sources_protocols_language_stats_and_build_command(dataset, capsys):
    code, out, _ = run_cli(["push", "--root", dataset, "--repo-id", "me/pick", "--dry-run"], capsys)
    card = out.partition("---- README.md ----")[2]
    assert code == 0 and card.lstrip().startswith("---\nlicense: apache-2.0")
    assert "- LeRobot\n" in card and "- lerobot-lang\n" in card and "scripted-expert demonstrations" in card
    assert f"**Build command:** `{read_build(dataset)['command']}`" in card
    assert "**Protocols:** none" in card and "`lerobot-lang check` passed (2 episodes" in card
    entries = read_episode_entries(dataset)
    paraphrases = [len(e["task_aug"]) for e in entries]
    assert f"min {min(paraphrases)}, mean {sum(paraphrases) / 2:.1f}, max {max(paraphrases)}" in card
    assert f"distinct task sentences: {len({e['task'] for e in entries})}" in card
    assert 'LeRobotDataset("me/pick", revision="v3.0"' in card and '"total_episodes": 2' in card


def test_language_stats_count_the_rows(dataset):
    stats = hub.language_stats(dataset)
    entries = read_episode_entries(dataset)
    commands = {s for e in entries for s in (e["task"], *e["task_aug"])}
    assert stats.episodes == 2 and stats.interjections == 0
    assert stats.paraphrases_min == min(len(e["task_aug"]) for e in entries)
    assert stats.vocabulary >= len({w for s in commands for w in tokenize(s)}) > 5
    assert 1 <= stats.templates <= len(commands) <= stats.sentences


def test_push_hands_the_card_to_lerobots_push_to_hub(dataset, monkeypatch, capsys):
    calls = []
    monkeypatch.setattr(LeRobotDataset, "push_to_hub", lambda self, **kwargs: calls.append((self, kwargs)))
    monkeypatch.setenv("HF_TOKEN", SECRET)
    code, out, err = run_cli(["push", "--root", dataset, "--repo-id", "me/pick", "--revision", "v1", "--private"], capsys)
    assert code == 0 and "pushed" in out and "(branch v1)" in out and SECRET not in out + err
    (ds, kwargs), = calls
    assert ds.repo_id == "me/pick" and ds.root == dataset and ds.revision == "main"
    assert kwargs["branch"] == "v1" and kwargs["private"] is True and "lerobot-lang" in kwargs["tags"]
    assert "paraphrases per episode" in kwargs["dataset_description"]


def test_a_failing_dataset_is_not_pushed(copy, monkeypatch, capsys):
    (copy / "meta/lerobot_lang/episodes.jsonl").write_text("not json\n")
    monkeypatch.setattr(hub, "push_dataset", lambda *a, **k: pytest.fail("push attempted"))
    monkeypatch.setenv("HF_TOKEN", SECRET)
    code, _, err = run_cli(["push", "--root", copy, "--repo-id", "me/pick"], capsys)
    assert code == 1 and "refusing to push" in err and "meta/lerobot_lang/episodes.jsonl" in err


def test_no_token_is_a_usage_error(dataset, monkeypatch, capsys):
    monkeypatch.delenv("HF_TOKEN", raising=False)
    monkeypatch.setattr(hub, "push_dataset", lambda *a, **k: pytest.fail("push attempted"))
    code, _, err = run_cli(["push", "--root", dataset, "--repo-id", "me/pick"], capsys)
    assert code == 2 and error_lines(err) == ["lerobot-lang: error: no Hugging Face token: run `hf auth login` or set HF_TOKEN"]


@pytest.mark.parametrize(("argv", "message"), [
    (["--repo-id", "me/pick", "--root", "/nonexistent/ds"], "/nonexistent/ds is not a directory"),
    (["--repo-id", "no//slashes", "--root", "."], "Repo id must be in the form"),
    (["--repo-id", "local/pick", "--root", "."], "must be OWNER/NAME on the hub"),
])
def test_bad_input_is_one_line_exit_2(argv, message, capsys):
    code, _, err = run_cli(["push", *argv], capsys)
    assert code == 2 and len(error_lines(err)) == 1 and message in err


def test_offline_push_fails_in_one_line_and_leaves_nothing(copy, scratch_tmp, monkeypatch, capsys):
    monkeypatch.setenv("HF_TOKEN", SECRET)
    before = tree(copy)
    code, out, err = run_cli(["push", "--root", copy, "--repo-id", "me/pick"], capsys)
    assert code == 1 and out == ""
    assert error_lines(err) == [
        "lerobot-lang push: error: cannot push to the hub (OfflineModeIsEnabled): Cannot reach "
        "http://127.0.0.1:9/api/repos/create: offline mode is enabled. To disable it, please unset the "
        "`HF_HUB_OFFLINE` environment variable."
    ]
    assert tree(copy) == before and list(scratch_tmp.iterdir()) == []


def test_unreachable_hub_fails_in_one_line_and_leaves_nothing(copy, tmp_path):
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    env = {**os.environ, "HF_HUB_OFFLINE": "0", "HF_ENDPOINT": "http://127.0.0.1:9", "HF_TOKEN": SECRET,
           "TMPDIR": str(scratch)}
    before = tree(copy)
    result = subprocess.run([LEROBOT_LANG, "push", "--root", copy, "--repo-id", "me/pick"], env=env,
                            capture_output=True, text=True, timeout=120, check=False)
    lines = error_lines(result.stderr)
    assert result.returncode == 1 and "Traceback" not in result.stderr and SECRET not in result.stderr, lines
    assert lines == ["lerobot-lang push: error: cannot push to the hub (ConnectError): [Errno 111] Connection refused"]
    assert tree(copy) == before and list(scratch.iterdir()) == []


def test_help_has_examples(capsys):
    code, out, _ = run_cli(["push", "--help"], capsys)
    assert code == 0 and "examples:" in out and "--dry-run" in out and "revision=" in out

