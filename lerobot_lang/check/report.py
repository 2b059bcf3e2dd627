"""The report model of ``lerobot-lang check``: findings, the report, the collector and the check's errors."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from lerobot_lang.errors import Failure, InputError

ERROR, WARNING, NOTE = "error", "warning", "note"
CHECKS = ("metadata", "schema", "episodes", "values", "language", "videos", "task_spec")
MAX_FINDINGS_PER_KIND = 20  # a broken feature is reported for its first episodes, then counted


class CheckInputError(InputError):
    """The path is not a dataset at all (no directory, no meta/info.json), or an unknown check: bad input."""


class DatasetCheckFailed(Failure):
    """A builder's finished dataset failed the check, so it was not published (exit code 1).

    The report's summary is the error's ``details``; ``report`` is the :class:`CheckReport` itself.
    """

    def __init__(self, report: CheckReport, out: Path):
        super().__init__(f"the built dataset failed lerobot-lang check, so nothing was written to {out}",
                         details=report.summary())
        self.report = report


@dataclass(frozen=True)
class Finding:
    """One problem (or note) found in a dataset."""

    check: str  # one of CHECKS
    severity: str  # "error" fails the check, "warning" and "note" do not
    file: str  # path relative to the dataset root
    field: str  # column, feature or key inside ``file`` ("" for the whole file)
    message: str
    episode: int | None = None

    def line(self) -> str:
        where = f"{self.file}: {self.field}" if self.field else self.file
        episode = "" if self.episode is None else f" (episode {self.episode})"
        return f"{self.severity.upper():7} [{self.check}] {where}{episode}: {self.message}"


@dataclass
class CheckReport:
    """The outcome of :func:`lerobot_lang.check.check_dataset`; ``checks_run`` names the families that ran."""

    root: Path
    repo_id: str
    episodes: int = 0
    frames: int = 0
    findings: list[Finding] = field(default_factory=list)
    checks_run: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.errors

    @property
    def errors(self) -> list[Finding]:
        return [f for f in self.findings if f.severity == ERROR]

    def to_json(self) -> str:
        return json.dumps(
            {
                "root": str(self.root),
                "repo_id": self.repo_id,
                "ok": self.ok,
                "episodes": self.episodes,
                "frames": self.frames,
                "checks_run": self.checks_run,
                "findings": [asdict(f) for f in self.findings],
            },
            indent=2,
        )

    def summary(self) -> str:
        verdict = "PASSED" if self.ok else f"FAILED with {len(self.errors)} error(s)"
        head = f"{self.repo_id} at {self.root}: {self.episodes} episodes, {self.frames} frames: {verdict}"
        lines = [head, f"checks: {', '.join(self.checks_run)}"]
        return "\n".join(lines + [f.line() for f in self.findings])


class Collector:
    """Gathers findings into a report; caps repeated (check, file, field, message-kind) findings."""

    def __init__(self, report: CheckReport):
        self.report = report
        self.counts: dict[tuple, int] = {}

    def add(self, check, severity, file, field_, message, episode=None, kind=None) -> None:
        key = (check, file, field_, kind or message)
        self.counts[key] = self.counts.get(key, 0) + 1
        if self.counts[key] <= MAX_FINDINGS_PER_KIND:
            self.report.findings.append(Finding(check, severity, str(file), field_, message, episode))

    def finish(self) -> None:
        for (check, file, field_, _), n in self.counts.items():
            if n > MAX_FINDINGS_PER_KIND:
                message = f"... and {n - MAX_FINDINGS_PER_KIND} more findings like the ones above"
                self.report.findings.append(Finding(check, NOTE, str(file), field_, message))
