"""ASOR's cut-out library: one RGBA sprite per object and per table cell of the 4x4 grid.

A library comes from a folder laid out like ASOR's ``objects_grid/proccessed`` (``<object>/<cell
1..16>.png``, RGBA cut-outs at 224x224 scale, resized here by frame/224 as ASOR resizes them by
128/224; seed-systems-facts §3.2) or from the sim's segmentation renders (:mod:`.sim_render`). Each
object has an object (shape) label and a colour label: ASOR's task spec is those two one-hots
(dissertation ch. 5, eq. 5.1: the discriminator classifies shape ``s`` and colour ``c``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from PIL import Image, UnidentifiedImageError

from lerobot_lang.errors import InputError

GRID_SIDE = 4
NUM_CELLS = GRID_SIDE * GRID_SIDE
ASOR_REFERENCE_SIZE = 224  # ASOR's cut-outs are cut from 224x224 photos
# ASOR's Gdataset.object_map: cut-out folder id -> (object, colour) (seed-systems-facts §3.1).
ASOR_OBJECT_MAP = {
    "1": ("plate", "white"), "2": ("box", "blue"), "3": ("qr-box", "black-white"), "4": ("towel", "white"),
    "5": ("bubble-wrap", "red"), "6": ("ring", "blue"), "7": ("bowl", "red"), "8": ("dumble", "black"),
}
LABELS_FILE = "labels.json"  # optional {"<folder>": {"object": ..., "color": ...}} beside the object folders


class SpriteError(InputError):
    """A sprite file cannot be used; the message names the file."""


@dataclass
class SpriteObject:
    """One object of the library: its labels and its cut-out per grid cell (1..16)."""

    name: str
    object_name: str
    color_name: str
    cells: dict[int, np.ndarray]  # cell -> RGBA uint8 (h, w, 4), already at frame scale
    sources: dict[int, str] = field(default_factory=dict)  # cell -> file (or render) it came from


@dataclass
class SpriteLibrary:
    """The objects ASOR pastes, with the label vocabularies of ``observation.asor_target``."""

    source: str
    objects: list[SpriteObject]

    @property
    def object_names(self) -> list[str]:
        return sorted({o.object_name for o in self.objects})

    @property
    def color_names(self) -> list[str]:
        return sorted({o.color_name for o in self.objects})

    def labels(self, index: int) -> tuple[int, int]:
        """``[object label, colour label]`` of object ``index``."""
        obj = self.objects[index]
        return self.object_names.index(obj.object_name), self.color_names.index(obj.color_name)

    def index_of(self, object_name: str, color_name: str) -> int:
        for k, obj in enumerate(self.objects):
            if (obj.object_name, obj.color_name) == (object_name, color_name):
                return k
        raise KeyError(f"no sprite for the {color_name} {object_name}")


def load_sprite_folder(folder: Path, frame_hw: tuple[int, int]) -> SpriteLibrary:
    """Read ``folder/<object>/<cell>.png`` (cells 1..16), scaled to a ``frame_hw`` frame.

    Object folders named 1..8 get ASOR's labels; ``labels.json`` may name others. Raises
    :class:`SpriteError` naming the first bad file (no alpha, empty alpha, larger than the frame).
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise SpriteError(f"sprite folder {folder} does not exist")
    names = _read_labels(folder)
    objects = []
    for object_dir in sorted((p for p in folder.iterdir() if p.is_dir()), key=_natural_key):
        cells, sources = {}, {}
        for path in sorted(object_dir.glob("*.png"), key=_natural_key):
            if not path.stem.isdigit() or not 1 <= int(path.stem) <= NUM_CELLS:
                raise SpriteError(f"{path}: sprite files must be named <cell>.png with cell 1..{NUM_CELLS}")
            cells[int(path.stem)] = _read_sprite(path, frame_hw)
            sources[int(path.stem)] = str(path)
        if not cells:
            continue
        object_name, color_name = names.get(object_dir.name, ASOR_OBJECT_MAP.get(object_dir.name,
                                                                                  (object_dir.name, "unknown")))
        objects.append(SpriteObject(object_dir.name, object_name, color_name, cells, sources))
    if len(objects) < 2:
        raise SpriteError(f"sprite folder {folder} needs at least 2 object folders of <cell>.png cut-outs "
                          f"(a target and a distractor), found {len(objects)}")
    return SpriteLibrary(source=str(folder.resolve()), objects=objects)


def _read_labels(folder: Path) -> dict[str, tuple[str, str]]:
    path = folder / LABELS_FILE
    if not path.is_file():
        return {}
    try:
        raw = json.loads(path.read_text(encoding="utf-8"))
        return {str(k): (str(v["object"]), str(v["color"])) for k, v in raw.items()}
    except (json.JSONDecodeError, AttributeError, KeyError, TypeError) as error:
        raise SpriteError(f"{path}: expected {{\"<folder>\": {{\"object\": ..., \"color\": ...}}}} ({error})") from error


def _read_sprite(path: Path, frame_hw: tuple[int, int]) -> np.ndarray:
    """One cut-out as RGBA uint8, resized from ASOR's 224 scale to the frame's."""
    try:
        with Image.open(path) as image:
            has_alpha = image.mode in ("RGBA", "LA", "PA") or "transparency" in image.info
            if not has_alpha:
                raise SpriteError(f"{path}: sprite has no alpha channel (mode {image.mode}); ASOR pastes by alpha")
            rgba = np.asarray(image.convert("RGBA"))
    except (UnidentifiedImageError, OSError) as error:
        raise SpriteError(f"{path}: not a readable image ({error})") from error
    if not rgba[..., 3].any():
        raise SpriteError(f"{path}: sprite alpha is empty (fully transparent)")
    h, w = frame_hw
    size = (max(1, round(rgba.shape[1] * w / ASOR_REFERENCE_SIZE)), max(1, round(rgba.shape[0] * h / ASOR_REFERENCE_SIZE)))
    scaled = transform_premultiplied(rgba, lambda img: cv2.resize(img, size, interpolation=cv2.INTER_AREA))
    check_sprite_fits(scaled, frame_hw, str(path))
    return scaled


def check_sprite_fits(rgba: np.ndarray, frame_hw: tuple[int, int], where: str) -> None:
    """Raise :class:`SpriteError` if a (scaled) sprite is larger than the frame."""
    if rgba.shape[0] > frame_hw[0] or rgba.shape[1] > frame_hw[1]:
        raise SpriteError(f"{where}: sprite is {rgba.shape[0]}x{rgba.shape[1]} at frame scale, larger than the "
                          f"{frame_hw[0]}x{frame_hw[1]} frame")


def transform_premultiplied(rgba: np.ndarray, transform) -> np.ndarray:
    """Apply an image ``transform`` (resize, warp) to RGBA in premultiplied alpha, so the colour of
    transparent pixels does not bleed into the sprite's edges; returns straight-alpha RGBA uint8."""
    alpha = rgba[..., 3:].astype(np.float32) / 255
    out = transform(np.concatenate([rgba[..., :3] * alpha, alpha * 255], axis=2).astype(np.float32))
    out = np.clip(out.reshape(*out.shape[:2], 4), 0, 255)
    out_alpha = out[..., 3:]
    color = np.divide(out[..., :3] * 255, out_alpha, out=np.zeros_like(out[..., :3]), where=out_alpha > 0)
    return np.concatenate([np.clip(color, 0, 255), out_alpha], axis=2).round().astype(np.uint8)


def crop_to_alpha(rgba: np.ndarray) -> np.ndarray:
    """The smallest box holding all non-transparent pixels of ``rgba``."""
    ys, xs = np.nonzero(rgba[..., 3])
    return rgba[ys.min(): ys.max() + 1, xs.min(): xs.max() + 1]


def _natural_key(path: Path) -> tuple:
    stem = path.stem if path.is_file() else path.name
    return (0, int(stem), "") if stem.isdigit() else (1, 0, stem)
