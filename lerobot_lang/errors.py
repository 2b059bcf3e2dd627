"""Errors and exit codes: the bottom layer every module may import (it imports nothing of ours).

Library code raises these; only the ``lerobot-lang`` command (:mod:`lerobot_lang.cli`) turns them
into one stderr line and an exit code:

* :class:`InputError` (bad arguments, files or fields; nothing was written) -> :data:`EXIT_INPUT` (2);
* :class:`Failure` (a failed check, an expert that gave up, a failed subprocess) -> :data:`EXIT_FAILED` (1).
"""

from __future__ import annotations

from pathlib import Path

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_INPUT = 2


class InputError(ValueError):
    """Bad input (an argument, a file or one of its fields), found before anything was written."""

    exit_code = EXIT_INPUT


class OutputExistsError(InputError, FileExistsError):
    """The output path exists and may not be replaced (no ``--overwrite``, or not a dataset)."""


class Failure(RuntimeError):
    """The input was fine but the job failed: a check, the scripted expert or a subprocess.

    ``details`` (e.g. a check report) is printed before the one-line message, never a traceback.
    """

    exit_code = EXIT_FAILED

    def __init__(self, message: str, details: str | None = None):
        super().__init__(message)
        self.details = details


class SubprocessFailed(Failure):
    """A tool run as a subprocess (``lerobot-train``, ``lerobot-eval``) exited non-zero."""

    def __init__(self, script: str, returncode: int, log: Path | None = None, last_line: str = ""):
        self.script, self.returncode, self.log = script, returncode, log
        reason = f": {last_line.strip()}" if last_line.strip() else ""
        where = f" (log: {log})" if log is not None else ""
        super().__init__(f"{script} failed with exit code {returncode}{reason}{where}")


def last_error_line(output: str) -> str:
    """The last non-blank line of a tool's output: for a Python traceback, the exception line."""
    lines = [line for line in output.splitlines() if line.strip()]
    return lines[-1] if lines else ""
