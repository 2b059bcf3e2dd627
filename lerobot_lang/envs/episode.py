"""The record one scripted-expert rollout produces; every dataset builder writes these."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Subtask:
    """A phase of an episode, written as a lerobot ``subtask`` language row."""

    start: int  # first frame index (inclusive)
    end: int  # last frame index (exclusive)
    text: str


@dataclass
class Interjection:
    """A mid-episode counter-order, written as a lerobot ``interjection`` language event."""

    frame: int
    text: str


@dataclass
class EpisodeRecord:
    """Frames and language of one episode.

    ``frames`` maps lerobot feature keys to arrays with a leading time axis T:
    ``observation.state`` (T,7) float32, ``action`` (T,7) float32, ``observation.objects`` (T,30)
    float32 (6 detection rows of 5, flattened) and ``observation.images.<cam>`` (T,H,W,3) uint8.
    """

    frames: dict[str, np.ndarray]
    task: str
    spec: dict
    task_aug: list[str] = field(default_factory=list)
    subtasks: list[Subtask] = field(default_factory=list)
    interjections: list[Interjection] = field(default_factory=list)
    success: bool = True
    info: dict = field(default_factory=dict)

    @property
    def length(self) -> int:
        return int(self.frames["action"].shape[0])


def to_jsonable(value):
    """numpy arrays and scalars as plain Python values (for JSON lines)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value
