"""Running the checks: :func:`check_dataset` (any dataset) and :func:`check_before_publish` (the builders' gate)."""

from __future__ import annotations

import importlib
from collections.abc import Iterable
from pathlib import Path

from lerobot_lang import sidecar
from lerobot_lang.check.report import (
    CHECKS,
    NOTE,
    CheckInputError,
    CheckReport,
    Collector,
    DatasetCheckFailed,
)


def select_checks(checks: Iterable[str] | None) -> list[str]:
    """The families to run, in :data:`CHECKS` order: ``metadata`` (which the others need) and ``checks``.

    ``None`` is every family; an unknown name raises :class:`CheckInputError` naming the valid ones.
    """
    if checks is None:
        return list(CHECKS)
    names = [str(name) for name in checks]
    unknown = [name for name in names if name not in CHECKS]
    if unknown:
        raise CheckInputError(f"unknown check(s) {', '.join(map(repr, unknown))}: choose from {', '.join(CHECKS)}")
    if not names:
        raise CheckInputError(f"no checks named: choose from {', '.join(CHECKS)}")
    return [name for name in CHECKS if name == "metadata" or name in names]


def check_dataset(root: Path, *, repo_id: str | None = None, videos: bool = True, progress: bool = True,
                  checks: Iterable[str] | None = None) -> CheckReport:
    """Run the checks on the dataset at ``root`` (see :mod:`lerobot_lang.check`).

    ``checks`` names the families to run (default: all); ``metadata`` always runs first, because the
    others need what it reads. ``videos=False`` skips the decoding (the slow part); ``progress``
    shows its tqdm bar. Raises :class:`CheckInputError` if ``root`` is not a dataset directory or a
    check name is unknown.
    """
    selected = select_checks(checks)
    root = Path(root).expanduser().resolve()
    if not root.is_dir():
        raise CheckInputError(f"{root} is not a directory")
    if not (root / "meta" / "info.json").is_file():
        raise CheckInputError(f"{root} is not a LeRobot dataset: no meta/info.json")
    report = CheckReport(root=root, repo_id=repo_id or default_repo_id(root))
    out = Collector(report)
    try:
        _run_checks(root, out, selected, videos, progress)
    finally:
        out.finish()
    return report


def default_repo_id(root: Path) -> str:
    """The repo id the build recorded (the sidecar's ``build.json``), else ``local/<name>``.

    An unreadable ``build.json`` is not the check's business here: it falls back to ``local/<name>``.
    """
    try:
        return sidecar.repo_id(root)
    except sidecar.SidecarError:
        return f"local/{Path(root).resolve().name}"


def _run_checks(root: Path, out: Collector, selected: list[str], videos: bool, progress: bool) -> None:
    from lerobot_lang.check import metadata
    from lerobot_lang.check.data import Dataset, load_data_files

    meta = metadata.load(root, out)
    out.report.checks_run.append("metadata")
    if meta is None:
        return
    info, episodes_meta, stats = meta
    files = load_data_files(root, out)
    out.report.episodes, out.report.frames = len(episodes_meta["episode_index"]), sum(f.table.num_rows for f in files)
    if not metadata.check_format(info, out):  # an older layout is rebuilt anyway: one line, not two
        metadata.check_catalog(root, out)
    metadata.check_stats_cover(info, stats, out)
    metadata.check_totals(info, out)
    dataset = Dataset(root, info, episodes_meta, stats, files, progress)
    for name in selected:
        if name == "metadata":
            continue
        if name == "videos" and not videos:
            out.add("videos", NOTE, "videos", "", "skipped (videos=False / --no-videos)")
            continue
        importlib.import_module(f"lerobot_lang.check.{name}").check(dataset, out)
        out.report.checks_run.append(name)


def check_before_publish(dataset: Path, out: Path) -> None:
    """Every builder's last step (``dataset_builders.writer``): check the staged ``dataset``, no progress bar.

    Raises :class:`DatasetCheckFailed` (exit code 1) if it fails, so that nothing is published to ``out``.
    """
    report = check_dataset(dataset, progress=False)
    if not report.ok:
        raise DatasetCheckFailed(report, out)
