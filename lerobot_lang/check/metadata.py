"""``metadata``: ``meta/info.json`` loads as lerobot's ``DatasetInfo``; ``meta/stats.json``,
``meta/tasks.parquet`` and ``meta/episodes/`` are there; the info totals match the data.

Every other family needs what this one reads, so it always runs first. It also names a dataset
built by an older lerobot-lang (:func:`check_format`: the 2-D ``observation.objects`` of format
version 1) and one whose class ids follow an older object-id map (:func:`check_catalog`), once,
instead of letting that surface later as shape errors or as attention on the wrong objects.
"""

from __future__ import annotations

from pathlib import Path

from lerobot_lang import sidecar
from lerobot_lang.check import lerobot_compat
from lerobot_lang.check.data import rel
from lerobot_lang.check.report import ERROR, Collector

EPISODE_COLUMNS = ("episode_index", "length", "dataset_from_index", "dataset_to_index", "data/chunk_index",
                   "data/file_index")


def load(root: Path, out: Collector):
    """(info, episodes metadata columns, stats), or None when the metadata cannot be read at all."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        info = lerobot_compat.load_info(root)
    except (ValueError, TypeError, KeyError) as error:
        out.add("metadata", ERROR, "meta/info.json", "", f"lerobot cannot read it: {error}")
        return None
    stats = None
    try:
        stats = lerobot_compat.load_stats(root)
    except (ValueError, TypeError) as error:
        out.add("metadata", ERROR, "meta/stats.json", "", f"lerobot cannot read it: {error}")
    if stats is None and not (root / "meta" / "stats.json").is_file():
        out.add("metadata", ERROR, "meta/stats.json", "", "missing")
    if not (root / "meta" / "tasks.parquet").is_file():
        out.add("metadata", ERROR, "meta/tasks.parquet", "", "missing")
    paths = sorted((root / "meta" / "episodes").glob("*/*.parquet"))
    if not paths:
        out.add("metadata", ERROR, "meta/episodes", "", "no episode metadata parquet files")
        return None
    tables = []
    for path in paths:
        table = pq.read_table(path)
        tables.append(table.select([c for c in table.column_names if not c.startswith("stats/")]))
    episodes = pa.concat_tables(tables, promote_options="permissive").to_pydict()
    missing = [c for c in EPISODE_COLUMNS if c not in episodes]
    if missing:
        out.add("metadata", ERROR, rel(root, paths[0]), ", ".join(missing), "missing episode metadata columns")
        return None
    episodes["_file"] = [rel(root, p) for p, t in zip(paths, tables, strict=True) for _ in range(t.num_rows)]
    return info, episodes, stats or {}


def check_format(info, out: Collector) -> bool:
    """One error for a dataset of an older lerobot-lang layout (see :data:`lerobot_lang.sidecar.FORMAT_VERSION`);
    whether there was one."""
    from lerobot_lang.policies.common.constants import OBJECTS_SHAPE, OBS_OBJECTS

    objects = info.features.get(OBS_OBJECTS)
    if objects is not None and len(objects["shape"]) >= 2:
        stored = f"{objects['dtype']}{[int(n) for n in objects['shape']]}"
        out.add("metadata", ERROR, "meta/info.json", f"features.{OBS_OBJECTS}",
                f"built by an older lerobot-lang ({OBS_OBJECTS} is {stored}): rebuild it with lerobot-lang build "
                f"(format version {sidecar.FORMAT_VERSION} stores the detections as a 1-D "
                f"float32{list(OBJECTS_SHAPE)}, which lerobot-edit-dataset can edit)")
        return True
    return False


def check_catalog(root: Path, out: Collector) -> None:
    """One error for a dataset whose class ids follow an older object-id map (``catalog_version``)."""
    from lerobot_lang.language.catalog import catalog_problem

    try:
        problem = catalog_problem(sidecar.read_build(root))
    except sidecar.SidecarError:
        return  # an unreadable build.json is the sidecar check's to report
    if problem:
        out.add("metadata", ERROR, rel(root, sidecar.build_path(root)), "catalog_version", problem)


def check_stats_cover(info, stats: dict, out: Collector) -> None:
    """Every numeric, image and video feature has statistics in ``meta/stats.json``: lerobot-train reads
    them for every camera (ImageNet or dataset stats) and normaliser, and fails on a missing key."""
    if not stats:
        return  # missing or unreadable: reported by load()
    for key, spec in info.features.items():
        if spec["dtype"] not in ("language", "string") and key not in stats:
            out.add("metadata", ERROR, "meta/stats.json", key, "no statistics for this feature (lerobot-train "
                    "fails on it; lerobot's edit tools rebuild stats.json from meta/episodes' stats/ columns)")


def check_totals(info, out: Collector) -> None:
    """``total_episodes`` and ``total_frames`` of ``meta/info.json`` against the report's counts."""
    report = out.report
    for name, actual in (("total_episodes", report.episodes), ("total_frames", report.frames)):
        if getattr(info, name) != actual:
            out.add("metadata", ERROR, "meta/info.json", name, f"says {getattr(info, name)}, the dataset has {actual}")
