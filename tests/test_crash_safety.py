"""kill -9 a ``lerobot-lang build languagepolicies --overwrite`` at random points: the dataset already at
--out is never damaged, and a rerun gives data identical to an uninterrupted build."""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lerobot_lang.cli import main

SAMPLE = Path("/work/shared/fixtures/languagepolicies_sample")
LEROBOT_LANG = Path(sys.executable).parent / "lerobot-lang"
KILLS = 3

pytestmark = pytest.mark.skipif(not SAMPLE.is_dir(), reason=f"LP sample fixture missing: {SAMPLE}")


def digest(root: Path) -> dict[str, str]:
    """sha256 of every file of a dataset (build.json names --out and so differs between builds)."""
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.name != "build.json"
    }


def data_digest(root: Path) -> dict[str, str]:
    return {k: v for k, v in digest(root).items() if k.startswith(("data/", "meta/lerobot_lang/"))}


def build_cmd(src: Path, out: Path) -> list:
    return [LEROBOT_LANG, "build", "languagepolicies", "--src", src, "--out", out, "--overwrite"]


def test_kill_9_never_damages_the_existing_dataset_and_a_rerun_completes(tmp_path):
    pick_only = tmp_path / "pick_only"
    pick_only.mkdir()
    shutil.copy(SAMPLE / "0grm2RA9ZnK_1.json", pick_only)
    out, reference = tmp_path / "ds", tmp_path / "reference"
    assert main([str(a) for a in build_cmd(pick_only, out)[1:]]) == 0  # in-process: one interpreter start less
    old = digest(out)

    started = time.monotonic()
    subprocess.run(build_cmd(SAMPLE, reference), check=True, capture_output=True, timeout=120)
    duration = time.monotonic() - started
    new = data_digest(reference)
    assert new != {k: v for k, v in old.items() if k in new}

    rng = np.random.default_rng(5)
    for _ in range(KILLS):
        build = subprocess.Popen(build_cmd(SAMPLE, out), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.3, 0.95) * duration)
        build.kill()  # SIGKILL: no cleanup code runs
        build.wait()
        if out.exists():
            now = digest(out)
            assert now == old or data_digest(out) == new, "a killed build left a damaged dataset at --out"
            old = now
        else:  # killed between moving the old dataset aside and moving the new one in
            aside = [p / "previous" for p in tmp_path.glob(".ds.partial-*") if (p / "previous").is_dir()]
            assert len(aside) == 1 and digest(aside[0]) == old

    subprocess.run(build_cmd(SAMPLE, out), check=True, capture_output=True, timeout=120)
    assert data_digest(out) == new
    assert not list(tmp_path.glob(".ds.partial-*"))
