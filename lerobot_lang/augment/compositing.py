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
clutter), so each sprite is warped once per episode, cropped to its non-transparent pixels, and
blended into all frames of the episode by a few vectorised calls per chunk of frames.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np

from lerobot_lang.augment.sprites import (
    GRID_SIDE,
    NUM_CELLS,
    SpriteLibrary,
    transform_premultiplied,
)

REFERENCE_FRAME = 128  # ASOR's jitter is in pixels of a 128x128 frame
JITTER_RANGE = (-4, 4)  # U{-4..3}: numpy's integers(low, high) excludes high
ROTATION_RANGE = (-15, 15)  # degrees, U{-15..14}
CORNER_NOISE_RANGE = (-10, 10)  # U{-10..9} / 224 of the frame side
CORNER_NOISE_SCALE = 224
CHUNK_FRAMES = 8  # frames blended per OpenCV call: the chunk and its tiles stay in the core's cache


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
class Paste:
    """One placed sprite, cropped to its non-transparent pixels inside the frame, ready to blend.

    ``keep`` is ``255 - alpha`` and ``color`` is ``rgb * alpha`` (straight colour times alpha), both
    uint16 and repeated over :data:`CHUNK_FRAMES` frames (``(CHUNK_FRAMES, h, w, 3)``), so each step
    of the blend is one call over a whole chunk of frames.
    """

    y: int
    x: int
    keep: np.ndarray
    color: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.keep.shape[1:3]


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


def prepare_pastes(library: SpriteLibrary, placements: list[Placement], frame_hw: tuple[int, int]) -> list[Paste]:
    """The placed sprites (in paste order) as :class:`Paste` tiles; sprites falling outside the frame are dropped."""
    pastes = []
    for placement in placements:
        sprite, x, y = transformed_sprite(library.objects[placement.object_index].cells[placement.cell], placement, frame_hw)
        paste = _paste_tile(sprite, x, y, frame_hw)
        if paste is not None:
            pastes.append(paste)
    return pastes


def _paste_tile(sprite: np.ndarray, x: int, y: int, frame_hw: tuple[int, int]) -> Paste | None:
    """Clip the RGBA ``sprite`` at (x, y) to the frame, crop it to its alpha > 0 box, precompute its blend terms."""
    h, w = frame_hw
    fy0, fy1, fx0, fx1 = max(y, 0), min(y + sprite.shape[0], h), max(x, 0), min(x + sprite.shape[1], w)
    if fy0 >= fy1 or fx0 >= fx1:
        return None
    part = sprite[fy0 - y: fy1 - y, fx0 - x: fx1 - x]
    ys, xs = np.nonzero(part[..., 3])
    if len(ys) == 0:
        return None
    part = part[ys.min(): ys.max() + 1, xs.min(): xs.max() + 1]
    alpha = part[..., 3:].astype(np.uint16)
    repeat = (CHUNK_FRAMES, *part.shape[:2], 3)
    return Paste(fy0 + int(ys.min()), fx0 + int(xs.min()), np.ascontiguousarray(np.broadcast_to(255 - alpha, repeat)),
                 np.ascontiguousarray(np.broadcast_to(part[..., :3] * alpha, repeat)))


def composite(frames: np.ndarray, pastes: list[Paste], out: np.ndarray | None = None) -> np.ndarray:
    """Paste ``pastes`` (later ones on top) onto every frame of ``frames`` (T, H, W, 3) uint8, into
    ``out`` (a new array by default; the converter passes its output slice).

    The blend is PIL's ``Image.paste(sprite, xy, mask=sprite)``, bit for bit:
    ``round((frame * (255 - a) + rgb * a) / 255)``, the numerator exact in uint16 (at most 255 * 255)
    and the rounding division done by OpenCV's ``convertScaleAbs`` (the quotient is never a tie).
    Frames go in chunks of :data:`CHUNK_FRAMES` (copied, then blended while in the core's cache);
    per chunk and sprite, four vectorised calls over the sprite's own tile only.
    """
    if out is None:
        out = np.empty_like(frames)
    wide = [np.empty(p.keep.shape, np.uint16) for p in pastes]
    narrow = [np.empty(p.keep.shape, np.uint8) for p in pastes]
    for t0 in range(0, len(out), CHUNK_FRAMES):
        t1 = min(t0 + CHUNK_FRAMES, len(out))
        if out is not frames:
            np.copyto(out[t0:t1], frames[t0:t1])
        for paste, numerator, blended in zip(pastes, wide, narrow, strict=True):
            h, w = paste.shape
            view = out[t0:t1, paste.y: paste.y + h, paste.x: paste.x + w]
            n, result = numerator[: t1 - t0], blended[: t1 - t0]
            np.multiply(view, paste.keep[: t1 - t0], out=n)
            np.add(n, paste.color[: t1 - t0], out=n)
            cv2.convertScaleAbs(n.reshape(-1, w * 3), dst=result.reshape(-1, w * 3), alpha=1 / 255)
            view[...] = result
    return out
