"""Atomic files: written to a temporary name beside the target, then renamed over it."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np


def _atomic(path: Path, write) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.chmod(tmp, 0o644)  # mkstemp makes 0600 files
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_savez(path, **arrays) -> Path:
    """``np.savez_compressed`` to ``path`` (which should end in .npz), atomically."""
    return _atomic(path, lambda f: np.savez_compressed(f, **arrays))


def atomic_write_json(path, obj) -> Path:
    return _atomic(path, lambda f: f.write((json.dumps(obj, indent=1) + "\n").encode()))


def atomic_write_bytes(path, data: bytes) -> Path:
    return _atomic(path, lambda f: f.write(data))
