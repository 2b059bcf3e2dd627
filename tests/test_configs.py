"""Every training config under ``configs/train/`` names a registered policy type with fields it has and a
video backend that exists, and the CPU presets are the sizes the README's recipe table gives."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from lerobot.policies.factory import make_policy_config

import lerobot_policy_lang  # noqa: F401  registers our policy types
from lerobot_lang.frame_cache import BACKEND

CONFIGS = sorted((Path(__file__).resolve().parents[1] / "configs" / "train").glob("*.yaml"))


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.stem)
def test_the_config_names_a_policy_type_with_these_fields_and_a_known_video_backend(path):
    config = yaml.safe_load(path.read_text())
    policy = dict(config["policy"])
    made = make_policy_config(policy.pop("type"), **policy)  # an unknown field or a bad value raises here
    assert made.device == "cpu"
    assert config["dataset"].get("video_backend", "pyav") in ("pyav", BACKEND)


def test_the_cpu_presets_are_small():
    presets = {p.stem.removesuffix("_tabletop_pick_cpu"): yaml.safe_load(p.read_text()) for p in CONFIGS
               if p.stem.endswith("_cpu")}
    assert set(presets) == {"fcvn", "vaegan_mdn", "tfa", "asor_ia", "asor_ea", "rvlnbert"}
    assert presets["fcvn"]["policy"]["backbone"] == "small" and presets["fcvn"]["policy"]["image_size"] == 64
    assert all(presets[t]["policy"]["image_size"] == 32 for t in ("vaegan_mdn", "tfa", "asor_ia", "asor_ea"))
    assert presets["rvlnbert"]["policy"]["n_steps"] == 4
    assert all(p["dataset"]["video_backend"] == BACKEND for p in presets.values())
