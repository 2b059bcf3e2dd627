"""Held-out loss of a policy checkpoint: every frame of a dataset through the policy's own ``forward``
in eval mode (its saved preprocessor, lerobot's delta timestamps and collate), losses averaged over frames.

    .venv/bin/python benchmarks/fcvn_val_loss.py CKPT DATASET_ROOT
"""

import json, sys, torch
from lerobot.configs import PreTrainedConfig
from lerobot.datasets.factory import resolve_delta_timestamps
from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
from lerobot.policies import make_pre_post_processors
from lerobot.policies.factory import get_policy_class
from lerobot.utils.collate import lerobot_collate_fn
import lerobot_policy_lang  # noqa: F401
torch.set_num_threads(1)
ckpt, root = sys.argv[1], sys.argv[2]
meta = LeRobotDatasetMetadata("local/val", root=root)
cfg = PreTrainedConfig.from_pretrained(ckpt)
policy = get_policy_class(cfg.type).from_pretrained(ckpt, dataset_meta=meta).eval()
pre, _ = make_pre_post_processors(policy.config, pretrained_path=ckpt)
ds = LeRobotDataset("local/val", root=root, video_backend="pyav", delta_timestamps=resolve_delta_timestamps(policy.config, meta))
sums, n = {}, 0
with torch.no_grad():
    for batch in torch.utils.data.DataLoader(ds, batch_size=32, collate_fn=lerobot_collate_fn):
        _, info = policy.forward(pre(batch)); k = len(batch["index"]); n += k
        for key, v in info.items(): sums[key] = sums.get(key, 0.0) + v * k
print(json.dumps({"checkpoint": ckpt, "frames": n, **{k: round(v / n, 4) for k, v in sums.items()}}))
