"""`lerobot-lang viz --policy`: the .rrd carries the policy's attention, predicted joints and phase."""

import subprocess
import sys
from pathlib import Path

from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.policies.factory import make_pre_post_processors
from lerobot.utils.feature_utils import dataset_to_policy_features
from rerun.experimental import RrdReader

from dataset_builders.sim import build_sim
from lerobot_lang.policies.languagepolicies.configuration_languagepolicies import (
    LanguagePoliciesConfig,
)
from lerobot_lang.policies.languagepolicies.modeling_languagepolicies import (
    LanguagePoliciesPolicy,
)

BIN = Path(sys.executable).parent


def save_untrained_lp(dataset_root: Path, out: Path) -> None:
    meta = LeRobotDataset("local/ds", root=dataset_root, video_backend="pyav").meta
    features = dataset_to_policy_features(meta.features)
    config = LanguagePoliciesConfig(device="cpu", mc_samples=4, max_length=64,
                                    input_features={k: v for k, v in features.items() if k != "action"},
                                    output_features={"action": features["action"]})
    LanguagePoliciesPolicy(config, dataset_stats=meta.stats).save_pretrained(out)
    pre, post = make_pre_post_processors(config, dataset_stats=meta.stats)
    pre.save_pretrained(out)
    post.save_pretrained(out)


def test_viz_with_policy_logs_attention_predictions_and_phase(tmp_path):
    data = tmp_path / "ds"
    build_sim("pick", 1, 0, data, camera_size=(32, 32))
    save_untrained_lp(data, tmp_path / "ckpt")
    out = tmp_path / "rrd" / "episode_0_lp.rrd"
    out.parent.mkdir()
    result = subprocess.run([str(BIN / "lerobot-lang"), "viz", "--root", str(data), "--out", str(out),
                             "--policy", str(tmp_path / "ckpt")], capture_output=True, text=True, timeout=300, check=False)
    assert result.returncode == 0, result.stderr[-3000:]
    rrd = Path(result.stdout.strip().splitlines()[-1])
    assert rrd == out.resolve() and [p.name for p in out.parent.iterdir()] == [out.name]  # no partial folder left
    entities = set(RrdReader(str(rrd)).store().schema().entity_paths())
    assert {"/attention", "/action/pred", "/policy/phase", "/observation.images.top/detections"} <= entities
    verify = subprocess.run([str(BIN / "rerun"), "rrd", "verify", str(rrd)], capture_output=True, text=True, check=False)
    assert verify.returncode == 0, verify.stderr
