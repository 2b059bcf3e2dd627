"""Does a VAE-GAN-family policy's latent know where its target is? (issue 16: why the family does not
pick unseen scenes).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/latent_probe.py \\
        --checkpoint outputs/tables/asor_table_5_1/train/tfa/checkpoints/last/pretrained_model \\
        --root outputs/tables/data/pick_350-fa592e00 [--unseen-root outputs/probe/pick_unseen_100]

The motor network reads only the encoder's mean mu_z (and its keypoints, with ``motor_keypoints``),
the task one-hot and the joints, so a policy can reach an unseen scene's target only if those carry
the target's image position ("mu_z" below: mu_z and the keypoints, when the policy has them;
"keypoints": the keypoints alone). This reads the
first ``--frames`` frames of every episode (the target has not moved yet), encodes them as the
policy does at inference, and fits probes from [mu_z ; task one-hot] to the target's box centre
(x, y in [0, 1] image units) on the first ``--train-episodes`` episodes of ``--root``; it reports R²
and the mean error in pixels of the camera on the rest of ``--root`` (scenes the encoder trained on)
and on ``--unseen-root`` (scenes it never saw). The same probes on the raw pixels the encoder reads
give the reference: what a probe of this size can read from the input itself.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch


def load_policy(checkpoint: str):
    from lerobot.configs import PreTrainedConfig
    from lerobot.policies.factory import get_policy_class
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    config = PreTrainedConfig.from_pretrained(checkpoint)
    policy = get_policy_class(config.type).from_pretrained(checkpoint, config=config)
    return policy.eval()


def episode_frames(root: str, camera_key: str, frames: int, stride: int):
    """(images (N, C, H, W), objects (N, 30), tasks [N], episode ids (N,)) of each episode's first frames."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset("local/probe", root=root, video_backend="pyav")
    images, objects, tasks, episodes = [], [], [], []
    for episode in range(dataset.meta.total_episodes):
        start = int(dataset.meta.episodes[episode]["dataset_from_index"])
        for offset in range(0, frames * stride, stride):
            item = dataset[start + offset]
            images.append(item[camera_key])
            objects.append(item["observation.objects"])
            tasks.append(item["task"])
            episodes.append(episode)
    return torch.stack(images), torch.stack(objects), tasks, np.array(episodes)


def target_centres(tasks: list[str], objects: torch.Tensor) -> tuple[np.ndarray, torch.Tensor]:
    """((N, 2) target box centres (x, y), (N,) target class ids)."""
    from lerobot_lang.policies.common.constants import OBJECT_ROW_DIM
    from lerobot_lang.policies.common.vaegan.task_codes import target_class_ids

    rows = objects.unflatten(-1, (-1, OBJECT_ROW_DIM))
    ids = target_class_ids(tasks, rows)
    match = rows[..., 0].round().long() == ids[:, None]
    row = rows[torch.arange(len(ids)), match.float().argmax(1)]
    return torch.stack([(row[:, 2] + row[:, 4]) / 2, (row[:, 1] + row[:, 3]) / 2], 1).numpy(), ids


@torch.no_grad()
def features(policy, images: torch.Tensor, ids: torch.Tensor) -> dict[str, np.ndarray]:
    from lerobot_lang.policies.common.vaegan.task_codes import task_one_hot

    task = task_one_hot(ids)
    frames = policy._network_frames(images)
    # what the motor reads of a frame: mu_z, then the encoder's keypoints when the policy has motor_keypoints
    encoded = [policy.encode(frames[i : i + 256], task[i : i + 256]) for i in range(0, len(frames), 256)]
    motor = torch.cat([torch.cat([mu, keypoints], 1) for mu, _, keypoints in encoded])
    out = {"mu_z": torch.cat([motor, task], 1).numpy(), "pixels": torch.cat([frames.flatten(1), task], 1).numpy()}
    if policy.config.motor_keypoints:  # the keypoints alone (with the task): where the soft arg-maxes point
        out["keypoints"] = torch.cat([torch.cat([k for *_, k in encoded]), task], 1).numpy()
    return out


def probes():
    from sklearn.linear_model import RidgeCV
    from sklearn.neural_network import MLPRegressor
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    return {
        "ridge": lambda: make_pipeline(StandardScaler(), RidgeCV(alphas=np.logspace(-3, 3, 13))),
        "mlp": lambda: make_pipeline(StandardScaler(), MLPRegressor(hidden_layer_sizes=(256, 256), alpha=1e-3, max_iter=800,
                                                                    early_stopping=True, random_state=0)),
    }


def score(model, x: np.ndarray, y: np.ndarray, pixels: int) -> dict[str, float]:
    prediction = model.predict(x)
    r2 = 1 - ((prediction - y) ** 2).sum(0) / ((y - y.mean(0)) ** 2).sum(0)
    error = np.linalg.norm(prediction - y, axis=1).mean() * pixels
    return {"r2_x": round(float(r2[0]), 3), "r2_y": round(float(r2[1]), 3), "error_px": round(float(error), 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--checkpoint", required=True, help="a VAE-GAN-family pretrained_model folder")
    parser.add_argument("--root", required=True, help="the dataset the policy trained on")
    parser.add_argument("--unseen-root", help="a dataset of scenes the policy never saw (build sim --seed 100000)")
    parser.add_argument("--train-episodes", type=int, default=250, help="episodes of --root the probes fit on")
    parser.add_argument("--frames", type=int, default=4, help="frames read per episode")
    parser.add_argument("--stride", type=int, default=3, help="frames between those read")
    parser.add_argument("--out", help="write the results as JSON here")
    args = parser.parse_args()

    policy = load_policy(args.checkpoint)
    camera = policy.config.camera_key
    images, objects, tasks, episodes = episode_frames(args.root, camera, args.frames, args.stride)
    y, ids = target_centres(tasks, objects)
    x = features(policy, images, ids)
    fit, held = episodes < args.train_episodes, episodes >= args.train_episodes
    sets = {"seen scenes (probe's held-out episodes)": (x, y, held)}
    if args.unseen_root:
        u_images, u_objects, u_tasks, _ = episode_frames(args.unseen_root, camera, args.frames, args.stride)
        u_y, u_ids = target_centres(u_tasks, u_objects)
        sets["unseen scenes"] = (features(policy, u_images, u_ids), u_y, np.ones(len(u_y), bool))
    pixels = images.shape[-1]
    results = {"checkpoint": args.checkpoint, "type": policy.config.type, "samples_fit": int(fit.sum()),
               "camera_px": pixels, "network_px": policy.config.image_shape[-1], "rows": []}
    for name, make in probes().items():
        for source in x:
            model = make().fit(x[source][fit], y[fit])
            row = {"probe": name, "input": source}
            for label, (features_, targets, mask) in sets.items():
                row[label] = score(model, features_[source][mask], targets[mask], pixels)
            results["rows"].append(row)
            print(json.dumps(row), flush=True)
    if args.out:
        with open(args.out, "w") as handle:
            json.dump(results, handle, indent=1)


if __name__ == "__main__":
    main()
