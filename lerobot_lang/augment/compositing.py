"""ASOR's synthetic-object placement and a vectorised alpha compositor.

Placement follows ASOR's ``image_transformer.py``/``Gdataset.py`` (seed-systems-facts §3.2), with
its pixel numbers written for 128x128 frames and scaled to the frame here:

* cell ``c`` of the 4x4 grid: ``x = ((c-1) mod 4) * W/5 + U{-4..3}``, ``y = ((c-1) div 4) * H/5 + U{-4..3}``
  (the sprite's top-left corner; a 25.6 px pitch at 128), objects in distinct cells;
* rotation ``U{-15..14}`` degrees, bicubic;
* perspective noise: the homography that moves each frame corner by ``U{-10..9}/224`` of the frame
  side. ASOR warps the whole image with it (after a fixed per-camera homography); here only the
  pasted sprites go through it, so the ASOR streams stay pixel-aligned with the source camera
  (O_DA and O_EAC compare pixel-wise with O_D and O_EA in eq. 5.5). The per-camera rectification
  of ASOR's own rig is not applied.

Everything pasted in an episode is drawn once (ASOR's ``apply_previous``: temporally consistent
clutter), so the sprites are flattened into one premultiplied layer and blended into all frames of
the episode in one numpy operation over the layer's bounding box.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np

from lerobot_lang.augment.sprites import GRID_SIDE, NUM_CELLS, SpriteLibrary, transform_premultiplied

REFERENCE_FRAME = 128  # ASOR's jitter is in pixels of a 128x128 frame
JITTER_RANGE = (-4, 4)  # U{-4..3}: numpy's integers(low, high) excludes high
ROTATION_RANGE = (-15, 15)  # degrees, U{-15..14}
CORNER_NOISE_RANGE = (-10, 10)  # U{-10..9} / 224 of the frame side
CORNER_NOISE_SCALE = 224


@dataclass(frozen=True)
class Placement:
    """One pasted sprite: which object, its grid cell, jitter (128-scale px), rotation, corner noise."""

    object_index: int
    cell: int
    jitter: tuple[int, int]  # (dx, dy)
    angle: int
    corner_noise: tuple[tuple[int, int], ...]  # 4 corners x (dx, dy), in 1/224 of the frame side

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Layer:
    """Flattened sprites: premultiplied colour and alpha (0..255) over the box ``y0:y1, x0:x1``."""

    box: tuple[int, int, int, int]  # y0, y1, x0, x1
    color: np.ndarray  # uint16 (h, w, 3), premultiplied, <= alpha
    alpha: np.ndarray  # uint16 (h, w, 1)


def draw_placements(rng: np.random.Generator, objects: list[int], cells: list[int] | None = None) -> list[Placement]:
    """ASOR placements for ``objects`` (in paste order), each in its own grid cell."""
    cells = cells or [int(c) + 1 for c in rng.choice(NUM_CELLS, size=len(objects), replace=False)]
    return [
        Placement(
            object_index=int(obj),
            cell=int(cell),
            jitter=tuple(int(v) for v in rng.integers(*JITTER_RANGE, size=2)),
            angle=int(rng.integers(*ROTATION_RANGE)),
            corner_noise=tuple(tuple(int(v) for v in corner) for corner in rng.integers(*CORNER_NOISE_RANGE, size=(4, 2))),
        )
        for obj, cell in zip(objects, cells, strict=True)
    ]


def cell_origin(cell: int, frame_hw: tuple[int, int]) -> tuple[float, float]:
    """Top-left (x, y) of grid cell ``cell`` (1..16) before jitter: a pitch of 1/5 of the frame."""
    h, w = frame_hw
    row, col = divmod(cell - 1, GRID_SIDE)
    return col * w / 5, row * h / 5


def transformed_sprite(rgba: np.ndarray, placement: Placement, frame_hw: tuple[int, int]) -> tuple[np.ndarray, int, int]:
    """The sprite after rotation and perspective noise, with its top-left (x, y) in the frame."""
    h, w = frame_hw
    rotated = _rotate(rgba, placement.angle)
    x0, y0 = cell_origin(placement.cell, frame_hw)
    dx, dy = placement.jitter
    x = x0 + dx * w / REFERENCE_FRAME - (rotated.shape[1] - rgba.shape[1]) / 2  # rotation keeps the centre
    y = y0 + dy * h / REFERENCE_FRAME - (rotated.shape[0] - rgba.shape[0]) / 2
    return _warp_in_frame(rotated, x, y, noise_homography(placement.corner_noise, frame_hw))


def noise_homography(corner_noise, frame_hw: tuple[int, int]) -> np.ndarray:
    """ASOR's perspective noise: the homography moving the frame's corners by ``corner_noise``/224 of its side."""
    h, w = frame_hw
    frame = np.float32([[0, 0], [w, 0], [w, h], [0, h]])
    moved = frame + np.float32(corner_noise) * np.float32([w, h]) / CORNER_NOISE_SCALE
    return cv2.getPerspectiveTransform(frame, moved)


def _rotate(rgba: np.ndarray, angle: float) -> np.ndarray:
    """Rotate by ``angle`` degrees (bicubic) on a canvas grown to hold the whole sprite."""
    h, w = rgba.shape[:2]
    matrix = cv2.getRotationMatrix2D(((w - 1) / 2, (h - 1) / 2), angle, 1.0)
    cos, sin = abs(matrix[0, 0]), abs(matrix[0, 1])
    out_w, out_h = int(np.ceil(w * cos + h * sin)), int(np.ceil(w * sin + h * cos))
    matrix[:, 2] += ((out_w - w) / 2, (out_h - h) / 2)
    return transform_premultiplied(rgba, lambda img: cv2.warpAffine(img, matrix, (out_w, out_h), flags=cv2.INTER_CUBIC,
                                                                 borderMode=cv2.BORDER_CONSTANT, borderValue=0))


def _warp_in_frame(rgba: np.ndarray, x: float, y: float, homography: np.ndarray) -> tuple[np.ndarray, int, int]:
    """Map the sprite placed at (x, y) through the frame ``homography``; return it and its new top-left."""
    h, w = rgba.shape[:2]
    local = np.float32([[0, 0], [w, 0], [w, h], [0, h]])
    mapped = cv2.perspectiveTransform((local + np.float32([x, y]))[None], homography)[0]
    origin = np.floor(mapped.min(axis=0))
    target = mapped - origin
    out_w, out_h = (max(int(np.ceil(v)), 1) for v in target.max(axis=0))
    matrix = cv2.getPerspectiveTransform(local, target.astype(np.float32))
    warped = transform_premultiplied(rgba, lambda img: cv2.warpPerspective(img, matrix, (out_w, out_h), flags=cv2.INTER_CUBIC,
                                                                        borderMode=cv2.BORDER_CONSTANT, borderValue=0))
    return warped, int(origin[0]), int(origin[1])


def build_layer(library: SpriteLibrary, placements: list[Placement], frame_hw: tuple[int, int]) -> Layer | None:
    """Flatten the placed sprites (later ones on top, Porter-Duff *over*) into one layer."""
    h, w = frame_hw
    color = np.zeros((h, w, 3), np.float32)
    alpha = np.zeros((h, w, 1), np.float32)
    for placement in placements:
        obj = library.objects[placement.object_index]
        sprite, x, y = transformed_sprite(obj.cells[placement.cell], placement, frame_hw)
        fy0, fy1, fx0, fx1 = max(y, 0), min(y + sprite.shape[0], h), max(x, 0), min(x + sprite.shape[1], w)
        if fy0 >= fy1 or fx0 >= fx1:
            continue
        part = sprite[fy0 - y: fy1 - y, fx0 - x: fx1 - x].astype(np.float32)
        a = part[..., 3:] / 255
        color[fy0:fy1, fx0:fx1] = part[..., :3] * a + color[fy0:fy1, fx0:fx1] * (1 - a)
        alpha[fy0:fy1, fx0:fx1] = a + alpha[fy0:fy1, fx0:fx1] * (1 - a)
    alpha8 = np.round(alpha * 255)
    ys, xs = np.nonzero(alpha8[..., 0])
    if len(ys) == 0:
        return None
    y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
    alpha8 = alpha8[y0:y1, x0:x1].astype(np.uint16)
    color8 = np.minimum(np.round(color[y0:y1, x0:x1]), alpha8).astype(np.uint16)
    return Layer((int(y0), int(y1), int(x0), int(x1)), color8, alpha8)


def composite(frames: np.ndarray, layer: Layer | None, out: np.ndarray | None = None) -> np.ndarray:
    """``layer`` over every frame of ``frames`` (T, H, W, 3) uint8 in one batched integer blend over
    the layer's box, into ``out`` (a new array by default; the converter passes its output slice).

    ``out = (frame * (255 - a) + colour_premultiplied * 255 + 127) // 255``: exact in uint16, as the
    premultiplied colour never exceeds the alpha (so the sum stays <= 255 * 255 + 127).
    """
    if out is None:
        out = frames.copy()
    elif out is not frames:
        out[...] = frames
    if layer is None:
        return out
    y0, y1, x0, x1 = layer.box
    region = out[:, y0:y1, x0:x1].astype(np.uint16)
    region *= 255 - layer.alpha
    region += layer.color * 255 + 127
    region //= 255
    out[:, y0:y1, x0:x1] = region
    return out
