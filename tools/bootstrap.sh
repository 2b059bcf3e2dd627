#!/usr/bin/env bash
# Find Python >= 3.12, create .venv if missing, install the project with its test extras.
# Re-running is cheap: the install is skipped while pyproject.toml and constraints.txt are unchanged.
# constraints.txt pins every dependency to the versions of a verified install (CI's); refresh it with
# tools/freeze_constraints.py (see the README).
set -euo pipefail
cd "$(dirname "$0")/.."

find_python() {
  local candidates=(python3.12 python3.13 python3)
  if command -v pyenv >/dev/null 2>&1; then
    local root; root="$(pyenv root)"
    candidates+=("$root"/versions/3.12*/bin/python3.12 "$root"/versions/3.13*/bin/python3.13)
  fi
  candidates+=(/usr/local/bin/python3.12 /usr/bin/python3.12 "$HOME"/.pyenv/versions/3.12*/bin/python3.12)
  for py in "${candidates[@]}"; do
    if command -v "$py" >/dev/null 2>&1 && "$py" -c 'import sys; sys.exit(sys.version_info < (3, 12))' 2>/dev/null; then
      command -v "$py"; return 0
    fi
  done
  echo "error: lerobot 0.6.1 needs Python >= 3.12 and none was found (tried python3.12, python3.13, pyenv versions)" >&2
  return 1
}

if [ ! -x .venv/bin/python ]; then
  PY="$(find_python)"
  echo "[bootstrap] creating .venv with $PY"
  "$PY" -m venv .venv
fi
STAMP=".venv/.installed-$(cat pyproject.toml constraints.txt | sha1sum | cut -c1-12)"
if [ ! -f "$STAMP" ]; then
  echo "[bootstrap] installing lerobot-lang and its dependencies (first time: a few minutes, torch is large)"
  .venv/bin/python -m pip install --quiet --upgrade pip
  .venv/bin/python -m pip install --quiet -e ".[test]" -c constraints.txt
  rm -f .venv/.installed-*
  touch "$STAMP"
fi
