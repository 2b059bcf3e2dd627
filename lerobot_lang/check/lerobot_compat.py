"""Every call of ``lerobot-lang check`` into lerobot's (and ``datasets``') internals: the one file to port.

Written against lerobot 0.6.1. The check families import nothing from lerobot; they go through:

* :func:`load_info`, :func:`load_stats`: ``lerobot.datasets.io_utils`` (``DatasetInfo``: ``features``,
  ``fps``, ``total_episodes``, ``total_frames``; see :func:`video_relpath` for ``video_path``);
* :func:`default_feature_keys`: ``lerobot.utils.constants.DEFAULT_FEATURES`` (lerobot's index columns);
* :func:`feature_arrow_schema`, :func:`cast_table`: ``lerobot.datasets.feature_utils.get_hf_features_from_features``
  and ``datasets.table.table_cast`` (the cast ``datasets`` applies when lerobot loads a parquet);
* :func:`validate_language_row`: the private row checks of
  ``lerobot.annotations.steerable_pipeline.writer`` (no public alias in 0.6.1);
* :class:`LanguageValidator`: ``steerable_pipeline.reader.EpisodeRecord``, ``.staging.EpisodeStaging``
  and ``.validator.StagingValidator`` (what ``lerobot-annotate`` runs before writing);
* :func:`decode_frame`: ``lerobot.datasets.video_utils.decode_video_frames`` (backend pyav).

Imports stay inside the functions: importing this module costs nothing.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

VIDEO_TOLERANCE_S = 1e-4  # lerobot's default LeRobotDataset(tolerance_s=...)


# ---------------------------------------------------------------- metadata


def load_info(root: Path):
    """``meta/info.json`` as lerobot's ``DatasetInfo``; raises ValueError, TypeError or KeyError if it cannot."""
    from lerobot.datasets.io_utils import load_info as lerobot_load_info

    return lerobot_load_info(root)


def load_stats(root: Path) -> dict | None:
    """``meta/stats.json`` as lerobot reads it (None when missing); raises ValueError or TypeError if it cannot."""
    from lerobot.datasets.io_utils import load_stats as lerobot_load_stats

    return lerobot_load_stats(root)


def video_relpath(info, camera: str, chunk_index: int, file_index: int) -> str:
    """The video file of ``camera`` in chunk/file, relative to the dataset root (``info.video_path``)."""
    return info.video_path.format(video_key=camera, chunk_index=chunk_index, file_index=file_index)


def default_feature_keys():
    """lerobot's own bookkeeping features (``index``, ``episode_index``, ``timestamp``, ...)."""
    from lerobot.utils.constants import DEFAULT_FEATURES

    return DEFAULT_FEATURES


# ---------------------------------------------------------------- schema


def feature_arrow_schema(key: str, spec: dict):
    """The arrow schema of lerobot's HF feature for the one feature ``key`` of ``info.json``."""
    from lerobot.datasets.feature_utils import get_hf_features_from_features

    return get_hf_features_from_features({key: spec}).arrow_schema


def cast_table(table, schema) -> None:
    """Cast the pyarrow ``table`` to ``schema`` as ``datasets`` does when lerobot loads a parquet.

    Raises ValueError, TypeError or NotImplementedError if it does not cast.
    """
    from datasets.table import table_cast

    table_cast(table, schema)


# ---------------------------------------------------------------- language


def validate_language_row(row: dict, column: str) -> None:
    """The checks lerobot's ``LanguageColumnsWriter`` applies to every staged row before writing it.

    ``column`` is ``"persistent"`` or ``"events"``; raises ValueError, KeyError or TypeError.
    """
    from lerobot.annotations.steerable_pipeline import writer as lerobot_writer

    lerobot_writer._validate_atom_invariants(row)
    lerobot_writer._validate_speech_atom(row)
    if column == "persistent":
        lerobot_writer._normalize_persistent_row(row)
    else:
        lerobot_writer._normalize_event_row(row)


@dataclass
class EpisodeLanguage:
    """One episode's language rows as stored, and where its frames are."""

    episode: int
    persistent: list[dict]  # the persistent rows (one frame's: they are the same on every frame)
    events: list[dict]  # every frame's event rows, each with its frame's ``timestamp``
    timestamps: tuple[float, ...]
    frame_indices: tuple[int, ...]
    data_file: Path  # relative to the dataset root
    row_offset: int  # the episode's first row in ``data_file``


class LanguageValidator:
    """lerobot's ``StagingValidator`` over episodes staged as ``lerobot-annotate`` stages them.

    A context manager (it owns the staging directory); :meth:`validate` returns (errors, warnings),
    each message as lerobot words it (``ep=N ...``).
    """

    def __init__(self, camera_keys: tuple[str, ...]):
        from lerobot.annotations.steerable_pipeline.validator import StagingValidator

        self._validator = StagingValidator(dataset_camera_keys=camera_keys)
        self._dir: tempfile.TemporaryDirectory | None = None

    def __enter__(self) -> LanguageValidator:
        self._dir = tempfile.TemporaryDirectory(prefix="lerobot_lang_check_")
        return self

    def __exit__(self, *exc) -> None:
        self._dir.cleanup()

    def validate(self, episodes: list[EpisodeLanguage]) -> tuple[list[str], list[str]]:
        from lerobot.annotations.steerable_pipeline.reader import EpisodeRecord
        from lerobot.annotations.steerable_pipeline.staging import EpisodeStaging

        staging_dir = Path(self._dir.name)
        records = []
        for ep in episodes:
            staging = EpisodeStaging(staging_dir, ep.episode)
            staging.write("plan", ep.persistent)
            staging.write("interjections", ep.events)
            records.append(EpisodeRecord(ep.episode, "", ep.timestamps, ep.frame_indices, ep.data_file,
                                         ep.row_offset, len(ep.frame_indices)))
        result = self._validator.validate(records, staging_dir)
        return list(result.errors), list(result.warnings)


# ---------------------------------------------------------------- videos


def decode_frame(path: Path, timestamp: float):
    """The frame of the video at ``path`` at ``timestamp`` (uint8, (1, C, H, W)), lerobot's pyav decoder.

    Within lerobot's default tolerance; PyAV/FFmpeg raise many exception types when it does not decode.
    """
    from lerobot.datasets.video_utils import decode_video_frames

    return decode_video_frames(path, [timestamp], VIDEO_TOLERANCE_S, backend="pyav", return_uint8=True)
