"""The record one scripted-expert rollout produces; every dataset builder writes these."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

ACTOR_FEATURE = "actor"
"""Per-frame int64 data column (shape (1,)): who executed the frame's step, :data:`ACTOR_EXPERT` (the
scripted expert, also with DART noise) or :data:`ACTOR_POLICY` (a DAgger rollout's policy). The frame's
``action`` is the expert's label either way. Not an ``observation.*`` key, so no policy reads it."""
ACTOR_EXPERT, ACTOR_POLICY = 0, 1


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
    float32 (6 detection rows of 5, flattened), ``observation.images.<cam>`` (T,H,W,3) uint8 and
    :data:`ACTOR_FEATURE` (T,1) int64.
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

    def frame_tasks(self) -> list[str]:
        """The instruction in force at each frame, lerobot's per-frame ``task``: the episode's task, then
        each interjection's text from its frame on (so that a policy reading ``task`` learns the counter-order)."""
        tasks = [self.task] * self.length
        for interjection in sorted(self.interjections, key=lambda i: i.frame):
            tasks[interjection.frame:] = [interjection.text] * (self.length - interjection.frame)
        return tasks


def to_jsonable(value):
    """numpy arrays and scalars as plain Python values (for JSON lines)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value
