"""Reconstruction grids of trained ``tfa`` / ``asor_ia`` / ``asor_ea`` checkpoints (seed 001, Fig. 5.5).

For a few frames of an ASOR-augmented dataset (``lerobot-lang augment asor-clutter``), each checkpoint's
visual network encodes the clean demo frame O_D and its cluttered copy O_DA (same frame plus 1-2
synthetic distractors) to the latent mean mu_z and decodes it with G. One PNG per checkpoint:

* rows: for each frame, "clean O_D" then "cluttered O_DA";
* columns: the input, G's frame reconstruction, G's masked reconstruction (``tfa`` m', ``asor_ea``
  M'; ``asor_ia`` has none), and for ``asor_ea`` the 16x16 task attention p_TFA (eq 5.10) upsampled
  and the masked input M = O (x) p_TFA its encoder sees, for ``tfa`` the teacher-masked frame m.

It also prints, over ``--eval-frames`` frames, the mean per-pixel MSE of G's frame reconstruction
against the clean frame O_D for both inputs (clutter removal, ASOR's goal, shows as a small
"cluttered" error, close to the "clean" one), and how much G's output varies over the frames.

Example::

    .venv/bin/python benchmarks/asor_reconstructions.py --root data/asorpol/pick_asor \\
        --repo-id local/pick_asor --out-dir benchmarks/figures \\
        --checkpoint outputs/asorres/tfa_pick/checkpoints/last/pretrained_model \\
        --checkpoint outputs/asorres/asor_ia_pick/checkpoints/last/pretrained_model \\
        --checkpoint outputs/asorres/asor_ea_pick/checkpoints/last/pretrained_model
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import torch
import torch.nn.functional as F
from PIL import Image

SUPPORTED = ("tfa", "asor_ia", "asor_ea")
OBJECTS = "observation.objects"


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", action="append", required=True, type=Path,
                        help="a pretrained_model folder of a tfa / asor_ia / asor_ea run (repeatable)")
    parser.add_argument("--root", type=Path, required=True, help="ASOR-augmented LeRobot dataset folder")
    parser.add_argument("--repo-id", required=True, help="its repo id, e.g. local/pick_asor")
    parser.add_argument("--out-dir", type=Path, default=Path("benchmarks/figures"))
    parser.add_argument("--frames", type=int, default=3, help="frames (each a clean + a cluttered row) per grid")
    parser.add_argument("--eval-frames", type=int, default=96, help="frames for the printed reconstruction MSE")
    parser.add_argument("--seed", type=int, default=0, help="which episodes/frames are drawn")
    return parser.parse_args(argv)


def fail(message: str) -> None:
    """Bad input: one line on stderr, exit code 2, nothing written."""
    print(f"asor_reconstructions: error: {message}", file=sys.stderr)
    raise SystemExit(2)


def policy_type(checkpoint: Path) -> str:
    config = checkpoint / "config.json"
    if not config.is_file():
        fail(f"{config} not found (pass a .../checkpoints/<step>/pretrained_model folder)")
    kind = json.loads(config.read_text()).get("type")
    if kind not in SUPPORTED:
        fail(f"{config} field 'type' is {kind!r}; this script draws {', '.join(SUPPORTED)}")
    return kind


def load_policy(checkpoint: Path):
    from lerobot.policies.factory import get_policy_class
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    policy = get_policy_class(policy_type(checkpoint)).from_pretrained(checkpoint)
    return policy.eval()


def pick_frames(dataset, count: int, seed: int) -> list[int]:
    """``count`` global frame indices, one per drawn episode, 20-60 % into the episode (target on the table)."""
    episodes = np.asarray(dataset.hf_dataset["episode_index"])
    unique = np.unique(episodes)
    chosen = np.random.default_rng(seed).choice(unique, size=count, replace=count > len(unique))
    rng = np.random.default_rng(seed + 1)
    indices = []
    for episode in chosen:
        rows = np.flatnonzero(episodes == episode)
        indices.append(int(rows[int(len(rows) * rng.uniform(0.2, 0.6))]))
    return indices


def load_batch(dataset, indices: list[int], camera_key: str) -> dict:
    items = [dataset[i] for i in indices]
    batch = {key: torch.stack([item[key] for item in items]) for key in (camera_key, f"{camera_key}_asor_da", OBJECTS)}
    batch[OBJECTS] = batch[OBJECTS].reshape(len(items), -1, 5)  # the dataset's (30,) rows as (6, 5)
    batch["task"] = [item["task"] for item in items]
    return batch


@torch.no_grad()
def visual_outputs(policy, frame: torch.Tensor, task: torch.Tensor, class_ids: torch.Tensor,
                   objects: torch.Tensor) -> dict[str, torch.Tensor]:
    """Named (B, C, H, W) images of one input through the policy's visual network (latent mean, no sampling)."""
    from lerobot_lang.policies.common.vaegan.task_codes import object_labels

    mu, _ = policy.encode(frame, task)
    generated = policy.generator(mu)
    out = {"input": frame, "G: frame": generated[0]}
    if policy.name == "tfa":
        out["G: masked m'"] = generated[1]
        out["teacher m"] = policy.teacher_masked_frame(frame, task, class_ids, object_labels(class_ids), objects)[0]
    elif policy.name == "asor_ea":
        attention, masked, _ = policy.attend(frame, task)
        out["G: masked M'"] = generated[1]
        out["p_TFA 16x16"] = F.interpolate(attention, size=frame.shape[-2:], mode="nearest").expand_as(frame)
        out["input M = O*p"] = masked
    return out


def target_codes(batch: dict) -> tuple[torch.Tensor, torch.Tensor]:
    from lerobot_lang.policies.common.vaegan.task_codes import (
        target_class_ids,
        task_one_hot,
    )

    class_ids = target_class_ids(batch["task"], batch[OBJECTS])
    return class_ids, task_one_hot(class_ids)


def grid_rows(policy, batch: dict) -> list[tuple[str, dict[str, torch.Tensor]]]:
    """[(row label, outputs)] for the clean and the cluttered input of every frame."""
    camera = policy.config.camera_key
    class_ids, task = target_codes(batch)
    clean = visual_outputs(policy, batch[camera], task, class_ids, batch[OBJECTS])
    cluttered = visual_outputs(policy, batch[f"{camera}_asor_da"], task, class_ids, batch[OBJECTS])
    rows = []
    for i, sentence in enumerate(batch["task"]):
        rows.append((f"clean O_D\n{sentence[:28]}", {k: v[i] for k, v in clean.items()}))
        rows.append(("cluttered O_DA", {k: v[i] for k, v in cluttered.items()}))
    return rows


def draw_grid(rows: list[tuple[str, dict[str, torch.Tensor]]], title: str, path: Path) -> None:
    columns = list(rows[0][1])
    figure, axes = plt.subplots(len(rows), len(columns), figsize=(1.25 * len(columns) + 0.9, 1.3 * len(rows)),
                                squeeze=False)
    for r, (label, images) in enumerate(rows):
        for c, name in enumerate(columns):
            axis = axes[r][c]
            axis.imshow(images[name].clamp(0, 1).permute(1, 2, 0).numpy(), interpolation="nearest")
            axis.set_xticks([])
            axis.set_yticks([])
            if r == 0:
                axis.set_title(name, fontsize=7)
            if c == 0:
                axis.set_ylabel(label, fontsize=6)
    figure.suptitle(title, fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=80)
    plt.close(figure)
    Image.open(path).convert("RGB").quantize(colors=128).save(path, optimize=True)  # committed: keep it small


@torch.no_grad()
def reconstruction_errors(policy, dataset, indices: list[int]) -> dict[str, float]:
    """Mean per-pixel MSE of G(mu_z) against the clean frame O_D, for clean and cluttered inputs, and the
    spread (per-pixel std over the frames, averaged) of G's outputs and of the clean inputs: a G that
    ignores its latent has a spread near 0."""
    camera = policy.config.camera_key
    totals = {"clean": 0.0, "cluttered": 0.0}
    outputs, inputs = [], []
    for start in range(0, len(indices), 32):
        batch = load_batch(dataset, indices[start : start + 32], camera)
        class_ids, task = target_codes(batch)
        for name, key in (("clean", camera), ("cluttered", f"{camera}_asor_da")):
            frame = visual_outputs(policy, batch[key], task, class_ids, batch[OBJECTS])["G: frame"]
            totals[name] += F.mse_loss(frame, batch[camera], reduction="sum").item() / batch[camera][0].numel()
            if name == "clean":
                outputs.append(frame)
                inputs.append(batch[camera])
    errors = {name: total / len(indices) for name, total in totals.items()}
    errors["G spread"] = torch.cat(outputs).std(0).mean().item()
    errors["input spread"] = torch.cat(inputs).std(0).mean().item()
    return errors


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    if not (args.root / "meta" / "info.json").is_file():
        fail(f"{args.root}/meta/info.json not found (not a LeRobot dataset)")
    dataset = LeRobotDataset(args.repo_id, root=args.root, video_backend="pyav")
    args.out_dir.mkdir(parents=True, exist_ok=True)
    grid_indices = pick_frames(dataset, args.frames, args.seed)
    eval_indices = pick_frames(dataset, args.eval_frames, args.seed + 100)
    for checkpoint in args.checkpoint:
        policy = load_policy(checkpoint)
        key = f"{policy.config.camera_key}_asor_da"
        if key not in dataset.meta.features:
            fail(f"{args.root} has no feature {key!r} (make it with `lerobot-lang augment asor-clutter`)")
        path = args.out_dir / f"{policy.name}_reconstructions.png"
        draw_grid(grid_rows(policy, load_batch(dataset, grid_indices, policy.config.camera_key)),
                  f"{policy.name}, step {checkpoint.resolve().parent.name} of {checkpoint.resolve().parents[2].name}",
                  path)
        errors = reconstruction_errors(policy, dataset, eval_indices)
        print(f"{policy.name}: wrote {path} ({path.stat().st_size // 1024} KB); MSE of G(mu_z) vs clean O_D over "
              f"{len(eval_indices)} frames: clean input {errors['clean']:.5f}, "
              f"cluttered input {errors['cluttered']:.5f}; "
              f"spread of G's outputs {errors['G spread']:.4f} vs inputs {errors['input spread']:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
