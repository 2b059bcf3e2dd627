"""The ``meta/lerobot_lang/`` sidecar of a dataset: its paths, its entry type, its readers and writers.

This module is the only one that spells the sidecar's paths; everything else goes through it.

Layout (under a dataset root; everything else is lerobot's own layout)::

    meta/lerobot_lang/episodes.jsonl   one EpisodeEntry per line, in episode order (the task spec)
    meta/lerobot_lang/build.json       {"command", "format_version", "repo_id", "fps", "robot_type",
                                        "total_episodes", "total_frames", "versions", "builder", ...
                                        builder params; after ``lerobot-lang repair`` also "repairs"}
    meta/lerobot_lang/episode_files/   files stored once per episode, not per frame (e.g. LP's image)
    meta/lerobot_lang/asor.json        what ``augment asor-clutter`` drew (labels, sprites, placements)

Why a sidecar: ``meta/info.json`` is parsed into lerobot's ``DatasetInfo``, which drops unknown keys,
and ``meta/episodes`` parquet files are rewritten (unknown columns lost) by ``aggregate_datasets`` and
``lerobot-edit-dataset``. A file under ``meta/`` travels with the dataset (``push_to_hub`` uploads the
whole folder); lerobot's edit tools do not copy or renumber it.

Episode uids: so that an entry can be found again after lerobot's tools renumbered, split or merged
the episodes, every frame of a dataset built since :data:`FORMAT_VERSION` 2 carries its episode's
uid in the int64 data column :data:`EPISODE_UID_FEATURE` (a plain data feature, so every lerobot
tool keeps it with its frames; lerobot's policy feature mapping ignores it: it is neither
``observation.*`` nor ``action``), and each entry records the same ``uid``. The uid is a content
hash of the episode (its entry without the index, and its frames), below 2**53 so that JSON and
``stats.json`` hold it exactly: unique across datasets, and equal only for identical episodes.
:func:`entries_for_uids` maps the episodes of an edited dataset back to their entries (and
:func:`entry_files` to their episode files); :func:`replace_sidecar` installs a rebuilt sidecar
with renames only (``lerobot-lang repair``, :mod:`lerobot_lang.repair`).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from collections.abc import Iterable
from pathlib import Path
from typing import Any, TypedDict

from lerobot_lang.errors import InputError

SIDECAR_DIR = Path("meta/lerobot_lang")
EPISODES_FILE = SIDECAR_DIR / "episodes.jsonl"
BUILD_FILE = SIDECAR_DIR / "build.json"
EPISODE_FILES_DIR = SIDECAR_DIR / "episode_files"
ASOR_FILE = SIDECAR_DIR / "asor.json"

FORMAT_VERSION = 2
"""The dataset layout a build records as ``format_version`` in ``build.json`` (none recorded = 1).

1: ``observation.objects`` float32[6, 5], no episode uids. 2: ``observation.objects`` float32[30]
(1-D, a name per field) and the :data:`EPISODE_UID_FEATURE` column with a ``uid`` per entry.
"""

EPISODE_UID_FEATURE = "episode_uid"
"""The int64 data column with each frame's episode uid (neither ``observation.*`` nor ``action``)."""

EPISODE_UID_SPEC = {"dtype": "int64", "shape": (1,), "names": None}
"""Its lerobot feature spec."""

UID_BITS = 53  # exact in JSON numbers and float64 stats


class SidecarError(InputError):
    """A sidecar file that cannot be read (bad JSON, missing field); the message names file and line."""


class EpisodeEntry(TypedDict):
    """One line of ``episodes.jsonl``: the machine-readable task spec of one episode."""

    episode_index: int
    length: int
    task: str
    spec: dict[str, Any]
    success: bool
    task_aug: list[str]
    subtasks: list[dict[str, Any]]  # {"start", "end", "text"}
    interjections: list[dict[str, Any]]  # {"frame", "text"}
    info: dict[str, Any]
    uid: int  # the episode's EPISODE_UID_FEATURE value (format version 2)
    files: list[str]  # its episode files, names relative to episode_files/ (format version 2)


ENTRY_KEYS = tuple(EpisodeEntry.__annotations__)


# ---------------------------------------------------------------- paths


def sidecar_dir(root: Path) -> Path:
    return Path(root) / SIDECAR_DIR


def episodes_path(root: Path) -> Path:
    return Path(root) / EPISODES_FILE


def build_path(root: Path) -> Path:
    return Path(root) / BUILD_FILE


def asor_path(root: Path) -> Path:
    return Path(root) / ASOR_FILE


def episode_files_dir(root: Path) -> Path:
    return Path(root) / EPISODE_FILES_DIR


def episode_file(root: Path, name: str) -> Path:
    """The path of one per-episode file ``name`` (a relative POSIX path, as in an entry's ``info.files``)."""
    parts = Path(name).parts
    if not parts or Path(name).is_absolute() or ".." in parts:
        raise SidecarError(f"episode file name {name!r} must be a relative path without '..'")
    return episode_files_dir(root) / name


def has_episode_entries(root: Path) -> bool:
    return episodes_path(root).is_file()


def has_sidecar(root: Path) -> bool:
    return sidecar_dir(root).is_dir()


# ---------------------------------------------------------------- episodes.jsonl


def iter_episode_lines(root: Path):
    """Yield ``(line number, entry or None, error or None)`` for each non-blank line of ``episodes.jsonl``.

    For readers that report every bad line (``lerobot-lang check``); others use :func:`read_episode_entries`.
    """
    path = episodes_path(root)
    with path.open(encoding="utf-8") as f:
        for number, line in enumerate(f, start=1):
            if not line.strip():
                continue
            try:
                entry = json.loads(line)
            except ValueError as error:
                yield number, None, f"line {number} is not JSON ({error})"
                continue
            if not isinstance(entry, dict):
                yield number, None, f"line {number} is not a JSON object"
            elif missing := [k for k in ("episode_index", "spec") if k not in entry]:
                yield number, None, f"line {number} lacks {', '.join(map(repr, missing))}"
            else:
                yield number, entry, None


def read_episode_entries(root: Path) -> list[EpisodeEntry]:
    """Every entry of ``episodes.jsonl`` in file order; :class:`SidecarError` names the first bad line."""
    path = episodes_path(root)
    if not path.is_file():
        raise SidecarError(f"{path} not found: the dataset was not built by lerobot-lang (no task specs)")
    entries = []
    for _, entry, error in iter_episode_lines(root):
        if error is not None:
            raise SidecarError(f"{path}: {error}")
        entries.append(entry)
    return entries


def read_episode_entries_or_none(root: Path) -> list[EpisodeEntry] | None:
    """The entries, or None for a dataset without a sidecar (any LeRobot dataset)."""
    return read_episode_entries(root) if has_episode_entries(root) else None


def episode_entry(root: Path, episode_index: int) -> EpisodeEntry | None:
    """The entry of one episode, or None if the dataset has no sidecar or no entry for it."""
    for entry in read_episode_entries_or_none(root) or []:
        if entry["episode_index"] == episode_index:
            return entry
    return None


def write_episode_entries(root: Path, entries: list[EpisodeEntry]) -> Path:
    path = episodes_path(root)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", encoding="utf-8") as f:
        for entry in entries:
            f.write(json.dumps(entry, sort_keys=True, ensure_ascii=False) + "\n")
    return path


# ---------------------------------------------------------------- build.json


def read_build(root: Path) -> dict:
    """``build.json``, or ``{}`` for a dataset without one; :class:`SidecarError` if it is not a JSON object."""
    path = build_path(root)
    if not path.is_file():
        return {}
    try:
        build = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise SidecarError(f"{path} is not readable JSON ({error})") from error
    if not isinstance(build, dict):
        raise SidecarError(f"{path} is not a JSON object")
    return build


def write_build(root: Path, build: dict) -> Path:
    path = build_path(root)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(build, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return path


def format_version(root: Path) -> int:
    """The ``format_version`` the build recorded (:data:`FORMAT_VERSION`); 1 for a build.json without one."""
    version = read_build(root).get("format_version", 1)
    return version if isinstance(version, int) else 1


def repo_id(root: Path) -> str:
    """The repo id the build recorded (``build.json``'s ``repo_id``), else ``local/<name of root>``."""
    recorded = read_build(root).get("repo_id")
    if isinstance(recorded, str) and recorded:
        return recorded
    return f"local/{Path(root).resolve().name}"


def builder(root: Path) -> str | None:
    """Which lerobot-lang builder wrote the dataset (``sim``, ``languagepolicies``, ``asor``), else None."""
    name = read_build(root).get("builder")
    return str(name) if name else None


# ---------------------------------------------------------------- episode uids


def episode_uid(entry: dict, arrays: dict) -> int:
    """The uid of one episode: a 53-bit blake2b hash of its entry and its frame arrays.

    ``entry`` is the episode's entry (its ``episode_index`` and ``uid`` are left out, so the uid
    survives renumbering); ``arrays`` maps each frame key to the episode's array (numpy-like:
    ``dtype``, ``shape``, ``tobytes()``), hashed in key order with their dtypes and shapes.
    """
    digest = hashlib.blake2b(digest_size=8)
    content = {key: value for key, value in entry.items() if key not in ("episode_index", "uid")}
    digest.update(json.dumps(content, sort_keys=True, ensure_ascii=False).encode("utf-8"))
    for key in sorted(arrays):
        array = arrays[key]
        digest.update(f"\0{key}\0{array.dtype.str}\0{tuple(array.shape)}\0".encode())
        digest.update(array.tobytes())
    return int.from_bytes(digest.digest(), "big") & ((1 << UID_BITS) - 1)


def entries_for_uids(uids: Iterable[int], entries: Iterable[dict]) -> tuple[list[dict | None], list[int]]:
    """For each of ``uids`` (episode order), the first of ``entries`` with that ``uid``, else None;
    also the positions without one. Entries without a ``uid`` (format version 1) never match."""
    by_uid: dict[int, dict] = {}
    for entry in entries:
        uid = entry.get("uid")
        if isinstance(uid, int):
            by_uid.setdefault(uid, entry)
    found = [by_uid.get(int(uid)) for uid in uids]
    return found, [k for k, entry in enumerate(found) if entry is None]


def entry_files(entry: dict) -> list[str]:
    """The episode files of an entry, names relative to ``episode_files/`` (see :func:`episode_file`)."""
    return [str(name) for name in entry.get("files") or []]


def copy_episode_files(source_root: Path, target_root: Path, names: Iterable[str]) -> None:
    """Copy the episode files ``names`` of ``source_root`` into ``target_root``'s sidecar."""
    for name in names:
        source, target = episode_file(source_root, name), episode_file(target_root, name)
        if not source.is_file():
            raise SidecarError(f"{source} not found (an episode file of {source_root})")
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, target)


def replace_sidecar(staged_root: Path, root: Path, aside: Path) -> None:
    """Install the sidecar written under ``staged_root`` as ``root``'s, by renames only.

    An old sidecar of ``root`` is first renamed to ``aside`` (the caller deletes it), so ``root`` has
    the old sidecar, then for an instant none, then the new one: never a half-written file.
    ``staged_root`` and ``aside`` must be on ``root``'s filesystem (e.g. a workspace next to it).
    """
    if sidecar_dir(root).exists():
        os.rename(sidecar_dir(root), aside)
    sidecar_dir(root).parent.mkdir(parents=True, exist_ok=True)
    os.rename(sidecar_dir(staged_root), sidecar_dir(root))


# ---------------------------------------------------------------- asor.json


def has_asor(root: Path) -> bool:
    return asor_path(root).is_file()


def read_asor(root: Path) -> dict:
    path = asor_path(root)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise SidecarError(f"{path} is not readable JSON ({error})") from error


def write_asor(root: Path, info: dict) -> Path:
    path = asor_path(root)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
    return path


# ---------------------------------------------------------------- copies


def copy_sidecar(source_root: Path, copy_root: Path) -> None:
    """Copy the sidecar of ``source_root`` into ``copy_root`` (lerobot's tools do not copy it)."""
    if sidecar_dir(source_root).is_dir():
        shutil.copytree(sidecar_dir(source_root), sidecar_dir(copy_root), dirs_exist_ok=True)
    sidecar_dir(copy_root).mkdir(parents=True, exist_ok=True)
