"""``language``: lerobot's own validators, the ones ``lerobot-annotate`` runs before writing.

Each row goes through the annotation writer's row checks, each episode through ``StagingValidator``
(style routing, camera field, interjection/speech pairs, plan refreshes), plus the writer's invariant
that the persistent rows are identical on every frame of an episode.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from lerobot_lang.check import lerobot_compat
from lerobot_lang.check.data import DataFile, Dataset, episode_slices
from lerobot_lang.check.report import ERROR, NOTE, WARNING, Collector

LANGUAGE_KEYS = ("language_persistent", "language_events")
VALIDATOR_FIELD = "language_persistent/language_events"


def check(ds: Dataset, out: Collector) -> None:
    """lerobot's annotation row checks and ``StagingValidator`` on the rows as stored."""
    info = ds.info
    declared = [k for k in LANGUAGE_KEYS if k in info.features]
    if not declared:
        out.add("language", NOTE, "meta/info.json", "features", "no language columns: nothing to check")
        return
    cameras = tuple(k for k, spec in info.features.items() if spec["dtype"] == "video")
    with lerobot_compat.LanguageValidator(cameras) as validator:
        for data in ds.files:
            if not all(k in data.table.column_names for k in declared):
                continue  # reported by the schema check
            episodes = []
            for episode, start, end in episode_slices(data):
                persistent, events = _episode_language(data, start, end, out, episode)
                episodes.append(lerobot_compat.EpisodeLanguage(
                    episode, persistent, events, tuple(float(t) for t in data.timestamp[start:end]),
                    tuple(int(i) for i in data.frame_index[start:end]), Path(data.relpath), start))
            errors, warnings = validator.validate(episodes)
            for severity, messages in ((ERROR, errors), (WARNING, warnings)):
                for message in messages:
                    out.add("language", severity, data.relpath, VALIDATOR_FIELD, f"lerobot's StagingValidator: "
                            f"{message}", episode=_episode_of(message), kind="validator")


def _episode_language(data: DataFile, start: int, end: int, out: Collector, episode: int):
    """(persistent rows, event rows with their frame's timestamp) of one episode; row checks on the way."""
    import pyarrow.compute as pc

    persistent, events = [], []
    if "language_persistent" in data.table.column_names:
        column = data.table.column("language_persistent").slice(start, end - start).combine_chunks()
        first = column.slice(0, 1)
        if not column.equals(first.take(np.zeros(len(column), dtype=np.int64))):
            out.add("language", ERROR, data.relpath, "language_persistent",
                    "the persistent rows differ between frames of the episode (lerobot's writer broadcasts one "
                    "slice to every frame)", episode=episode)
        persistent = [row for row in (first.to_pylist()[0] or [])]
        _check_rows(persistent, "persistent", data, out, episode)
    if "language_events" in data.table.column_names:
        column = data.table.column("language_events").slice(start, end - start).combine_chunks()
        lengths = pc.list_value_length(column).to_numpy(zero_copy_only=False)
        for offset in np.flatnonzero(np.nan_to_num(lengths, nan=0) > 0):
            frame_rows = column.slice(int(offset), 1).to_pylist()[0]
            _check_rows(frame_rows, "events", data, out, episode)
            events += [{**row, "timestamp": float(data.timestamp[start + offset])} for row in frame_rows]
    return persistent, events


def _check_rows(rows: list[dict], column: str, data: DataFile, out: Collector, episode: int) -> None:
    """Each row through lerobot's annotation writer checks (the writer refuses rows that fail them)."""
    for row in rows:
        try:
            lerobot_compat.validate_language_row(_decoded_tool_calls(row), column)
        except (ValueError, KeyError, TypeError) as error:
            out.add("language", ERROR, data.relpath, f"language_{column}", f"invalid row: {error}",
                    episode=episode, kind="row")


def _decoded_tool_calls(row: dict) -> dict:
    """Tool calls read back from an arrow JSON column are strings; the checks want dicts."""
    calls = row.get("tool_calls")
    if calls and any(isinstance(c, str) for c in calls):
        try:
            return {**row, "tool_calls": [json.loads(c) if isinstance(c, str) else c for c in calls]}
        except ValueError:
            return row
    return row


def _episode_of(message: str) -> int | None:
    head = message.partition(" ")[0].partition(":")[0]
    return int(head[3:]) if head.startswith("ep=") and head[3:].isdigit() else None
