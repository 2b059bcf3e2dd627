"""``constraints.txt`` pins exactly what this venv installed for ``lerobot_policy_lang[test]``
(``tools/bootstrap.sh`` installs with it; ``tools/freeze_constraints.py`` refreshes it)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_constraints_match_the_installed_dependency_closure():
    done = subprocess.run([sys.executable, ROOT / "tools" / "freeze_constraints.py", "--check"],
                          capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 0, done.stderr
    pins = [line for line in (ROOT / "constraints.txt").read_text().splitlines() if line and not line.startswith("#")]
    names = [line.split("==")[0] for line in pins]
    assert all("==" in line for line in pins) and {"lerobot", "torch", "mujoco", "pytest-xdist"} <= set(names)
    assert "lerobot-policy-lang" not in names and names == sorted(names)
    assert "-c constraints.txt" in (ROOT / "tools" / "bootstrap.sh").read_text()
