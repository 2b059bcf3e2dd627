"""Held-out loss of a policy checkpoint: the frames of a dataset through the policy's own ``forward``
in eval mode (its saved preprocessor, lerobot's delta timestamps and collate), losses averaged over frames.

    .venv/bin/python benchmarks/fcvn_val_loss.py CKPT DATASET_ROOT [--stride K]

``--stride K`` scores every K-th frame only (a cheaper estimate for training curves).
"""

import argparse
import json

import torch


def load_checkpoint(ckpt: str, **policy_kwargs):
    """(policy in eval mode, its saved preprocessor, postprocessor) of a ``pretrained_model`` folder."""
    from lerobot.configs import PreTrainedConfig
    from lerobot.policies import make_pre_post_processors
    from lerobot.policies.factory import get_policy_class

    import lerobot_policy_lang  # noqa: F401  (registers our policy types)

    cfg = PreTrainedConfig.from_pretrained(ckpt)
    policy = get_policy_class(cfg.type).from_pretrained(ckpt, **policy_kwargs).eval()
    pre, post = make_pre_post_processors(policy.config, pretrained_path=ckpt)
    return policy, pre, post


def held_out_losses(ckpt: str, root: str, stride: int = 1) -> dict:
    """{"frames": n, <each forward() info key>: mean over the scored frames}."""
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
    from lerobot.utils.collate import lerobot_collate_fn

    meta = LeRobotDatasetMetadata("local/val", root=root)
    policy, pre, _ = load_checkpoint(ckpt, dataset_meta=meta)
    ds = LeRobotDataset("local/val", root=root, video_backend="pyav",
                        delta_timestamps=resolve_delta_timestamps(policy.config, meta))
    subset = torch.utils.data.Subset(ds, range(0, len(ds), stride))
    sums, n = {}, 0
    with torch.no_grad():
        for batch in torch.utils.data.DataLoader(subset, batch_size=32, collate_fn=lerobot_collate_fn):
            _, info = policy.forward(pre(batch))
            k = len(batch["index"])
            n += k
            for key, v in info.items():
                sums[key] = sums.get(key, 0.0) + v * k
    return {"frames": n, **{k: round(v / n, 4) for k, v in sums.items()}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoint")
    parser.add_argument("root")
    parser.add_argument("--stride", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(json.dumps({"checkpoint": args.checkpoint, **held_out_losses(args.checkpoint, args.root, args.stride)}))


if __name__ == "__main__":
    main()
