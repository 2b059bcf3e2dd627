"""``lerobot-lang repair``: rebuild the sidecar of a dataset that lerobot's edit tools changed.

lerobot's ``lerobot-edit-dataset`` (``delete_episodes``, ``split``, ``merge``, ``remove_feature``)
writes a new dataset folder (an in-place edit moves the original to ``<root>_old`` first) with
lerobot's own files only: our sidecar (task specs, build record, episode files, ``asor.json``) is
not copied, and the episodes may be renumbered. The frames keep their ``episode_uid`` column
(:data:`lerobot_lang.sidecar.EPISODE_UID_FEATURE`), so :func:`repair_sidecar` finds each episode's
entry by its uid in the sidecars of the datasets it was made from (``sources``, plus the dataset's
own sidecar if it has one), renumbers the entries in the dataset's episode order, copies their
episode files, renumbers the episodes of ``asor.json`` (augmented datasets), writes the build record
with a ``repairs`` note, and installs the new sidecar.

Atomic: the new sidecar is written in a ``.<name>.partial-<pid>`` workspace next to the dataset and
installed by renames (:func:`lerobot_lang.sidecar.replace_sidecar`); it is checked
(``lerobot-lang check``'s ``task_spec`` family) and rolled back if the check fails. Nothing is
written when an episode has no entry in any source (:class:`RepairInputError`, exit code 2).
"""

from __future__ import annotations

import copy
import os
import shlex
from dataclasses import dataclass, field
from pathlib import Path

from lerobot_lang import sidecar
from lerobot_lang.errors import Failure, InputError
from lerobot_lang.publish import workspace_for


class RepairInputError(InputError):
    """The dataset cannot be repaired from the given sources; nothing was written."""


@dataclass
class RepairReport:
    """What :func:`repair_sidecar` did."""

    root: Path
    episodes: int
    sources: dict[str, int] = field(default_factory=dict)  # source root -> episodes taken from it
    changed: bool = True

    def summary(self) -> str:
        if not self.changed:
            return f"{self.root}: the sidecar already matches its {self.episodes} episodes; nothing to repair"
        taken = ", ".join(f"{n} from {source}" for source, n in self.sources.items())
        return f"repaired the sidecar of {self.root}: {self.episodes} episodes ({taken})"


@dataclass
class _Source:
    root: Path
    entries: list[dict]
    asor: dict | None


def repair_sidecar(root: Path, sources: list[Path] | tuple[Path, ...] = (), *,
                   command: str | None = None) -> RepairReport:
    """Rebuild ``root``'s sidecar from the entries of ``sources`` (and of ``root`` itself), matched by uid.

    Raises :class:`RepairInputError` (nothing written) if ``root`` is not a dataset with the uid column,
    a source has no sidecar, or an episode's uid is in no source; :class:`~lerobot_lang.errors.Failure`
    if the repaired sidecar fails the ``task_spec`` check (the old one is put back).
    """
    root = Path(root).expanduser().resolve()
    if not (root / "meta" / "info.json").is_file():
        raise RepairInputError(f"{root} is not a LeRobot dataset (no meta/info.json)")
    uids, lengths = dataset_episode_uids(root)
    candidates = _load_sources(root, sources)
    if not candidates:
        raise RepairInputError(f"{root} has no sidecar ({sidecar.EPISODES_FILE}) to repair from: name the "
                               f"dataset(s) it was made from with --from SRC (an in-place lerobot-edit-dataset "
                               f"keeps the original as {root.name}_old)")
    # Augmented sources first: an augmented episode has its source episode's uid, and more sidecar (asor.json).
    ranked = sorted(candidates, key=lambda s: s.asor is None)
    found = [sidecar.entries_for_uids(uids, source.entries)[0] for source in ranked]
    picks = [next(((source, matched[k]) for source, matched in zip(ranked, found, strict=True)
                   if matched[k] is not None), None) for k in range(len(uids))]
    missing = [episode for episode, pick in enumerate(picks) if pick is None]
    if missing:
        shown = ", ".join(f"{episode} (uid {uids[episode]})" for episode in missing[:5])
        raise RepairInputError(f"{len(missing)} episode(s) of {root} have no entry in "
                               f"{', '.join(str(s.root) for s in ranked)}: {shown}; pass --from the dataset(s) "
                               "they were made from")
    entries = []
    for episode, (source, entry) in enumerate(picks):
        if entry.get("length") != lengths[episode]:
            raise RepairInputError(f"episode {episode} of {root} has {lengths[episode]} frames, its entry in "
                                   f"{source.root} (uid {uids[episode]}) says {entry.get('length')}")
        entries.append({**copy.deepcopy(entry), "episode_index": episode})
    if sidecar.has_episode_entries(root) and _current_entries(root) == entries:
        return RepairReport(root, len(entries), changed=False)
    asor = _merged_asor(root, picks)
    build = _repaired_build(root, picks, entries, command)
    report = RepairReport(root, len(entries))
    for source, _ in picks:
        report.sources[str(source.root)] = report.sources.get(str(source.root), 0) + 1
    _install(root, entries, build, asor, picks)
    return report


def dataset_episode_uids(root: Path) -> tuple[list[int], list[int]]:
    """(uid, frame count) of each episode 0..N-1 of ``root``, from its data parquet files."""
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    files = sorted((Path(root) / "data").glob("*/*.parquet"))
    if not files:
        raise RepairInputError(f"{root} has no data parquet files")
    column = sidecar.EPISODE_UID_FEATURE
    tables = []
    for path in files:
        if column not in pq.read_schema(path).names:
            raise RepairInputError(f"{path} has no {column!r} column: only datasets built by lerobot-lang "
                                   f"(format version {sidecar.FORMAT_VERSION}) can be matched to their task specs; "
                                   "rebuild it with lerobot-lang build")
        tables.append(pq.read_table(path, columns=["episode_index", column]))
    table = pa.concat_tables(tables)
    episodes = table.column("episode_index").to_numpy()
    values = table.column(column).combine_chunks()
    while pa.types.is_list(values.type) or pa.types.is_fixed_size_list(values.type):
        values = values.flatten()
    values = values.to_numpy(zero_copy_only=False)
    order = np.unique(episodes)
    if not np.array_equal(order, np.arange(len(order))):
        raise RepairInputError(f"{root}: episode indices are not 0..{len(order) - 1}")
    uids, lengths = [], []
    for episode in order:
        own = values[episodes == episode]
        if (own != own[0]).any():
            raise RepairInputError(f"{root}: episode {episode}'s frames carry different {column} values")
        uids.append(int(own[0]))
        lengths.append(len(own))
    return uids, lengths


def _load_sources(root: Path, sources) -> list[_Source]:
    roots = [root] if sidecar.has_episode_entries(root) else []
    for source in sources:
        source = Path(source).expanduser().resolve()
        if not sidecar.has_episode_entries(source):
            raise RepairInputError(f"--from {source}: no sidecar ({sidecar.EPISODES_FILE}) there")
        if source not in roots:
            roots.append(source)
    try:
        return [_Source(r, sidecar.read_episode_entries(r), sidecar.read_asor(r) if sidecar.has_asor(r) else None)
                for r in roots]
    except sidecar.SidecarError as error:
        raise RepairInputError(error) from error


def _current_entries(root: Path) -> list[dict] | None:
    try:
        return sidecar.read_episode_entries(root)
    except sidecar.SidecarError:
        return None


def _merged_asor(root: Path, picks: list[tuple[_Source, dict]]) -> dict | None:
    """``asor.json`` with each episode's draw, renumbered; None if no episode comes from an augmented source."""
    with_asor = [source for source, _ in picks if source.asor is not None]
    if not with_asor:
        return None
    if len(with_asor) != len(picks):
        raise RepairInputError(f"{root}: some episodes come from augmented datasets (asor.json) and some from "
                               "datasets without; merge only augmented datasets with each other")
    first = with_asor[0].asor
    shared = {key: value for key, value in first.items() if key not in ("episodes", "command", "source_root")}
    for source in with_asor[1:]:
        theirs = {key: value for key, value in source.asor.items() if key not in ("episodes", "command", "source_root")}
        if theirs != shared:
            raise RepairInputError(f"{root}: the asor.json of {source.root} and {with_asor[0].root} differ (labels, "
                                   "sprites, camera or seed): their observation.asor_target labels do not mix")
    episodes = []
    for index, (source, entry) in enumerate(picks):
        draws = {draw.get("episode_index"): draw for draw in source.asor.get("episodes", [])}
        if entry["episode_index"] not in draws:
            raise RepairInputError(f"{source.root}: asor.json has no draw for episode {entry['episode_index']}")
        episodes.append({**draws[entry["episode_index"]], "episode_index": index})
    sources = list(dict.fromkeys(str(source.root) for source in with_asor))
    return {**first, "episodes": episodes, "source_root": first.get("source_root"),
            "command": first.get("command"), "repaired_from": sources}


def _repaired_build(root: Path, picks, entries: list[dict], command: str | None) -> dict:
    """The first source's build record with the new totals and a ``repairs`` note (no stale ``repo_id``)."""
    sources = list(dict.fromkeys(source.root for source, _ in picks))
    builds = [sidecar.read_build(source) for source in sources]
    build = {key: value for key, value in builds[0].items() if key != "repo_id"}
    if root in sources:  # the dataset's own record: keep its repo id
        build = dict(sidecar.read_build(root)) or build
    build["total_episodes"] = len(entries)
    build["total_frames"] = sum(entry["length"] for entry in entries)
    note = {"command": command or shlex.join(["repair_sidecar", str(root)]),
            "sources": [str(source) for source in sources]}
    other_builds = [b.get("command") for b in builds[1:] if b.get("command") != builds[0].get("command")]
    if other_builds:
        note["other_builds"] = other_builds
    build["repairs"] = [*build.get("repairs", []), note]
    return build


def _install(root: Path, entries: list[dict], build: dict, asor: dict | None, picks) -> None:
    """Write the new sidecar in a workspace next to ``root``, install it, check it, roll back on failure."""
    from lerobot_lang.check import check_dataset

    with workspace_for(root) as workspace:
        staged = workspace / "staged"
        sidecar.write_episode_entries(staged, entries)
        sidecar.write_build(staged, build)
        if asor is not None:
            sidecar.write_asor(staged, asor)
        for (source, entry), new in zip(picks, entries, strict=True):
            try:
                sidecar.copy_episode_files(source.root, staged, sidecar.entry_files(entry))
            except sidecar.SidecarError as error:
                raise RepairInputError(f"episode {new['episode_index']}: {error}") from error
        aside = workspace / "previous_sidecar"
        sidecar.replace_sidecar(staged, root, aside)
        report = check_dataset(root, checks=["task_spec"], videos=False, progress=False)
        if not report.ok:
            os.rename(sidecar.sidecar_dir(root), workspace / "rejected_sidecar")
            if aside.exists():
                os.rename(aside, sidecar.sidecar_dir(root))
            raise Failure(f"the repaired sidecar of {root} failed lerobot-lang check; the old one was kept",
                          details=report.summary())
