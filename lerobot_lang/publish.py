"""Atomic, checked output of a dataset folder: what every builder and ``augment`` share.

A job writes into a hidden ``.<OUT name>.partial-<pid>/`` workspace next to OUT and publishes with
one rename when the result passes ``lerobot-lang check``. A killed job leaves only that hidden
folder, which the next job into the same OUT removes (after restoring an old dataset it had moved
aside, if it died mid-swap). An existing OUT is replaced only with ``overwrite``::

    out = prepare_output(out, overwrite)
    with workspace_for(out) as workspace:
        ...  # write workspace / "dataset"
        publish(workspace / "dataset", out, workspace, overwrite)
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

from lerobot_lang.errors import OutputExistsError


def check_output_dir(out: Path, overwrite: bool) -> Path:
    """Return ``out`` resolved, or raise :class:`OutputExistsError` if a job may not write there."""
    out = Path(out).expanduser().resolve()
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"output path {out} exists and is not a directory")
    if out.exists() and not overwrite:
        raise OutputExistsError(f"output directory {out} already exists (use overwrite=True / --overwrite to replace it)")
    if out.exists() and any(out.iterdir()) and not (out / "meta" / "info.json").is_file():
        raise OutputExistsError(f"refusing to overwrite {out}: it is not empty and not a LeRobot dataset")
    return out


def prepare_output(out: Path, overwrite: bool) -> Path:
    """Clean up after dead jobs into ``out``, then check that this job may write it; ``out`` resolved."""
    out = Path(out).expanduser().resolve()
    if out.parent.is_dir():
        _remove_stale_workspaces(out)
    return check_output_dir(out, overwrite)


@contextlib.contextmanager
def workspace_for(out: Path) -> Iterator[Path]:
    """A fresh ``.<name>.partial-<pid>`` folder next to ``out``, removed when the job ends."""
    out.parent.mkdir(parents=True, exist_ok=True)
    workspace = out.parent / f".{out.name}.partial-{os.getpid()}"
    shutil.rmtree(workspace, ignore_errors=True)
    workspace.mkdir()
    try:
        yield workspace
    finally:
        shutil.rmtree(workspace, ignore_errors=True)


def publish(dataset: Path, out: Path, workspace: Path, overwrite: bool) -> None:
    """Check the finished ``dataset`` (``lerobot-lang check``: schema, episodes, values, language
    columns, video decoding, task specs), then move it to ``out``; an old ``out`` is moved aside
    into ``workspace`` first. A failed check raises ``DatasetCheckFailed`` and publishes nothing."""
    from lerobot_lang.check import check_before_publish

    check_before_publish(dataset, out)
    if out.exists():
        check_output_dir(out, overwrite)  # it may have appeared while we were building
        os.rename(out, workspace / "previous")
    os.rename(dataset, out)


def _remove_stale_workspaces(out: Path) -> None:
    """Delete the workspaces of dead jobs into ``out``; restore a dataset one had moved aside."""
    for workspace in out.parent.glob(f".{out.name}.partial-*"):
        pid = workspace.name.rpartition("-")[2]
        if not pid.isdigit() or _process_alive(int(pid)):
            continue
        previous = workspace / "previous"
        if previous.is_dir() and not out.exists():
            os.rename(previous, out)
        shutil.rmtree(workspace)


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
