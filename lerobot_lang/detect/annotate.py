"""``detect annotate``: a copy of any LeRobot dataset with a camera, with the detector's rows as
``observation.objects`` (issue 18), so that LanguagePolicies and FCVN-attention train on it.

Every frame of the camera goes through the detector in order (decoded by lerobot's reader), and
lerobot's own ``modify_features`` writes the copy with the new 1-D float32 feature of 30 values named
``row0.class_id`` ... ``row5.xmax`` (an existing ``observation.objects``, e.g. a sim build's oracle rows,
is replaced with ``replace``) and lerobot's ``recompute_stats`` adds its statistics. lerobot-lang's sidecar is copied when the source has one. The copy is
written in a hidden workspace next to OUT, checked with ``lerobot-lang check`` and renamed into place
(:mod:`lerobot_lang.publish`): a failed or killed run leaves OUT as it was.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from lerobot_lang.detect.model import HeatmapDetector, load_detector
from lerobot_lang.errors import InputError
from lerobot_lang.policies.common.constants import (
    OBJECTS_SHAPE,
    OBS_OBJECTS,
    TOP_CAMERA,
    object_feature_names,
)

OBJECTS_FEATURE = {"dtype": "float32", "shape": list(OBJECTS_SHAPE), "names": object_feature_names()}


def detect_all_frames(dataset, model: HeatmapDetector, camera_key: str, batch: int = 64) -> np.ndarray:
    """(total_frames, 30) rows of every frame of ``dataset``'s ``camera_key``, in frame order."""
    from tqdm import tqdm

    out = np.zeros((len(dataset), OBJECTS_SHAPE[0]), dtype=np.float32)
    for start in tqdm(range(0, len(dataset), batch), desc="detecting", unit="batch"):
        indices = range(start, min(start + batch, len(dataset)))
        frames = torch.stack([dataset[i][camera_key] for i in indices])  # (B, 3, H, W) float in [0, 1]
        with torch.no_grad():
            out[start:start + len(indices)] = model.detect(frames).reshape(len(indices), -1).numpy()
    return out


def annotate(root: Path, model_dir: Path, out: Path, camera_key: str = TOP_CAMERA, replace: bool = False,
             overwrite: bool = False) -> Path:
    """Write ``out``: ``root`` with ``observation.objects`` from the detector in ``model_dir``."""
    from lerobot.datasets.dataset_tools import modify_features, recompute_stats
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata

    import lerobot_policy_lang  # noqa: F401  (the frame cache backend)
    from lerobot_lang.publish import prepare_output, publish, workspace_for
    from lerobot_lang.sidecar import copy_sidecar, has_sidecar

    root = Path(root)
    if not (root / "meta" / "info.json").is_file():
        raise InputError(f"{root}: not a LeRobot dataset (no meta/info.json)")
    meta = LeRobotDatasetMetadata("local/annotate", root=root)
    if camera_key not in meta.features:
        cameras = [k for k, v in meta.features.items() if v["dtype"] in ("video", "image")]
        raise InputError(f"{root}: no camera {camera_key!r} (cameras: {', '.join(cameras) or 'none'}); pass --camera-key")
    if OBS_OBJECTS in meta.features and not replace:
        raise InputError(f"{root}: already has {OBS_OBJECTS}; pass --replace to write the detector's rows instead")
    model = load_detector(model_dir)
    out = prepare_output(Path(out), overwrite)
    dataset = LeRobotDataset("local/annotate", root=root, video_backend="frame_cache")
    rows = detect_all_frames(dataset, model, camera_key)
    with workspace_for(out) as workspace:
        source = dataset
        if OBS_OBJECTS in meta.features:  # lerobot adds only new features: drop the old rows first
            source = modify_features(dataset, remove_features=[OBS_OBJECTS], output_dir=workspace / "without",
                                     repo_id=f"local/{out.name}")
        annotated = modify_features(source, add_features={OBS_OBJECTS: (rows, OBJECTS_FEATURE)},
                                    output_dir=workspace / "dataset", repo_id=f"local/{out.name}")
        recompute_stats(annotated)  # modify_features writes no stats for an added feature
        if has_sidecar(root):
            copy_sidecar(root, workspace / "dataset")
        publish(workspace / "dataset", out, workspace, overwrite)
    return out
