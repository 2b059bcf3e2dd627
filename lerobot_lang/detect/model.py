"""A small heat-map detector for LanguagePolicies' detection rows (issue 18), trained from scratch.

CenterNet's recipe (Zhou et al. 2019, "Objects as Points") at a CPU's size: a strided conv trunk
(output stride 4, dilated convs for context) and three 1x1 heads on its map: a per-class centre
heat-map (class ids 0..23; 0 is "another object", as the sim's distractors), the box's (height,
width) in map cells and the centre's offset from its cell's middle (cells). Decoding keeps one class per cell (its
best), the cells that are a 3x3 local maximum above ``score_threshold``, and the ``max_detections``
best of them as rows ``[class_id, ymin, xmin, ymax, xmax]`` (``policies/common/constants``), best
score first; unused rows are zeros, as the oracle's hidden objects.

Why this and not torchvision's detection models: the scene is a fixed camera over a table with
objects of a known size range, one object per location, and the latency goal is 20 ms a 128² image
on one core. Measured untrained on one loaded core (``benchmarks/detector_latency.py``, RESULTS.md):
this net 14 ms a 128² frame, torchvision's ssdlite320_mobilenet_v3_large 74 ms,
fasterrcnn_mobilenet_v3_large_320_fpn 247 ms, fcos_resnet50_fpn 1,077 ms. Weights and config are a folder (``model.safetensors`` + ``config.json``), loaded with no hub.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from lerobot_lang.errors import InputError
from lerobot_lang.policies.common.constants import (
    N_CLASS_IDS,
    N_DETECTIONS,
    OBJECT_ROW_DIM,
)

CONFIG_NAME = "config.json"
WEIGHTS_NAME = "model.safetensors"
FORMAT = "lerobot_lang.heatmap_detector/1"


@dataclass
class DetectorConfig:
    image_size: tuple[int, int] = (64, 64)
    """(H, W) the network reads; frames of another size are resized to it."""
    widths: tuple[int, int, int] = (24, 48, 64)
    """Channels of the trunk's three stages (stride 2, 4, then two dilated convs at stride 4)."""
    n_classes: int = N_CLASS_IDS
    """Heat-map channels: one per class id 0..n_classes-1 (0: an object of no LP class)."""
    score_threshold: float = 0.3
    """A cell is a detection when its best class's heat is above this."""
    max_detections: int = N_DETECTIONS
    """Rows written (LP's 6)."""
    format: str = FORMAT
    """The folder's format (checked on load)."""
    stride: int = field(default=4, init=False)
    """Output stride of the trunk (fixed by its layers)."""

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


def conv(in_channels: int, out_channels: int, stride: int = 1, dilation: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(in_channels, out_channels, 3, stride, dilation, dilation=dilation, bias=False),
                         nn.BatchNorm2d(out_channels), nn.ReLU(inplace=True))


class HeatmapDetector(nn.Module):
    """Frames (B, 3, H, W) in [0, 1] -> (heat logits (B, C, h, w), size (B, 2, h, w), offset (B, 2, h, w))."""

    def __init__(self, config: DetectorConfig):
        super().__init__()
        self.config = config
        w1, w2, w3 = config.widths
        self.trunk = nn.Sequential(conv(3, w1, 2), conv(w1, w1), conv(w1, w2, 2), conv(w2, w2),
                                   conv(w2, w3, dilation=2), conv(w3, w3, dilation=4))
        self.heat = nn.Conv2d(w3, config.n_classes, 1)
        self.size = nn.Conv2d(w3, 2, 1)
        self.offset = nn.Conv2d(w3, 2, 1)
        nn.init.constant_(self.heat.bias, -4.6)  # CenterNet's prior: sigmoid = 0.01 everywhere at the start

    def forward(self, frames: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        features = self.trunk(self.network_frames(frames))
        return self.heat(features), self.size(features), self.offset(features)

    def network_frames(self, frames: torch.Tensor) -> torch.Tensor:
        if tuple(frames.shape[-2:]) != tuple(self.config.image_size):
            frames = F.interpolate(frames, size=tuple(self.config.image_size), mode="bilinear", align_corners=False)
        return frames

    @torch.no_grad()
    def detect(self, frames: torch.Tensor) -> torch.Tensor:
        """(B, max_detections, 5) detection rows of uint8 (B, H, W, 3) or float (B, 3, H, W) frames."""
        if frames.dtype == torch.uint8:
            frames = frames.permute(0, 3, 1, 2).float() / 255
        heat, size, offset = self(frames)
        return decode(heat, size, offset, self.config)


def decode(heat: torch.Tensor, size: torch.Tensor, offset: torch.Tensor, config: DetectorConfig) -> torch.Tensor:
    """Detection rows (B, K, 5) of the heads' outputs: per cell its best class; 3x3 peaks above the
    threshold; the K best, as [class_id, ymin, xmin, ymax, xmax] in [0, 1] image units."""
    b, _, h, w = heat.shape
    score, label = torch.sigmoid(heat).max(dim=1)  # (B, h, w)
    peak = score == F.max_pool2d(score[:, None], 3, 1, 1)[:, 0]
    score = torch.where(peak & (score > config.score_threshold), score, torch.zeros_like(score))
    k = config.max_detections
    best, cells = score.flatten(1).topk(min(k, h * w), dim=1)  # (B, K)
    ys, xs = cells // w, cells % w
    offsets = offset.flatten(2).gather(2, cells[:, None].expand(-1, 2, -1))  # (B, 2, K)
    sizes = size.flatten(2).gather(2, cells[:, None].expand(-1, 2, -1)).clamp(min=0)
    cy = (ys + offsets[:, 0] + 0.5) / h  # the cell's middle plus the offset, in image units
    cx = (xs + offsets[:, 1] + 0.5) / w
    half_h, half_w = sizes[:, 0] / (2 * h), sizes[:, 1] / (2 * w)
    boxes = torch.stack([cy - half_h, cx - half_w, cy + half_h, cx + half_w], -1)
    rows = torch.cat([label.flatten(1).gather(1, cells)[..., None].float(), boxes.clamp(0, 1)], dim=-1)
    rows = torch.where((best > 0)[..., None], rows, torch.zeros_like(rows))
    if rows.shape[1] < k:
        rows = torch.cat([rows, rows.new_zeros(b, k - rows.shape[1], OBJECT_ROW_DIM)], dim=1)
    return rows


def save_detector(model: HeatmapDetector, out: Path, extra: dict | None = None) -> Path:
    """``out/config.json`` and ``out/model.safetensors`` (written to ``out.tmp`` and renamed)."""
    import shutil

    from safetensors.torch import save_file

    out = Path(out)
    tmp = out.with_name(out.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    save_file({k: v.detach().contiguous() for k, v in model.state_dict().items()}, str(tmp / WEIGHTS_NAME))
    (tmp / CONFIG_NAME).write_text(json.dumps({**model.config.to_dict(), **({"training": extra} if extra else {})},
                                              indent=1))
    if out.exists():
        shutil.rmtree(out)
    tmp.rename(out)
    return out


def load_detector(folder: Path) -> HeatmapDetector:
    """The detector saved in ``folder`` (eval mode); InputError naming the file and field when it is not one."""
    from safetensors.torch import load_file

    folder = Path(folder)
    config_path, weights = folder / CONFIG_NAME, folder / WEIGHTS_NAME
    if not config_path.is_file() or not weights.is_file():
        raise InputError(f"{folder}: not a detector folder (needs {CONFIG_NAME} and {WEIGHTS_NAME}; "
                         "make one with lerobot-lang detect train)")
    try:
        raw = json.loads(config_path.read_text())
    except json.JSONDecodeError as error:
        raise InputError(f"{config_path}: not JSON ({error})") from None
    if raw.get("format") != FORMAT:
        raise InputError(f"{config_path}: field 'format' is {raw.get('format')!r}, expected {FORMAT!r}")
    known = {"image_size", "widths", "n_classes", "score_threshold", "max_detections", "format"}
    config = DetectorConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in raw.items() if k in known})
    model = HeatmapDetector(config)
    try:
        model.load_state_dict(load_file(str(weights)))
    except RuntimeError as error:
        raise InputError(f"{weights}: weights do not fit {config_path} ({str(error).splitlines()[0]})") from None
    return model.eval()
