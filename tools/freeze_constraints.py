"""Write ``constraints.txt``: the exact version of every installed package that ``lerobot-lang[test]`` needs.

It walks the requirements of the installed project (``lerobot_policy_lang``, with its ``test`` extra) through the
installed distributions, following extras and environment markers as pip does, so packages that
happen to be in the venv for another reason (a linter installed by hand) stay out. Run it in a venv
that passed the suite (``make test``), then commit the file:

    .venv/bin/python tools/freeze_constraints.py            # rewrites constraints.txt
    .venv/bin/python tools/freeze_constraints.py --check    # exit 1 if constraints.txt is out of date

``tools/bootstrap.sh`` installs with ``-c constraints.txt``, so a fresh machine gets what CI tested.
"""

from __future__ import annotations

import argparse
import sys
from importlib import metadata
from pathlib import Path

from packaging.markers import default_environment
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]
PROJECT = "lerobot_policy_lang"  # the distribution name in pyproject.toml (lerobot finds plugins by the prefix)
HEADER = """\
# Exact versions of everything lerobot-lang[test] installs, from a venv that passed `make test`.
# tools/bootstrap.sh installs with `pip install -c constraints.txt`. Refresh (after changing
# pyproject.toml's dependencies, in a venv that passes the suite):
#   .venv/bin/python tools/freeze_constraints.py
"""


def closure(project: str, extras: tuple[str, ...]) -> dict[str, str]:
    """canonical name -> installed version of ``project`` and everything it requires (with ``extras``)."""
    found: dict[str, str] = {}
    todo: list[tuple[str, frozenset[str]]] = [(project, frozenset(extras))]
    seen: set[tuple[str, frozenset[str]]] = set()
    while todo:
        name, wanted = todo.pop()
        if (name, wanted) in seen:
            continue
        seen.add((name, wanted))
        try:
            dist = metadata.distribution(name)
        except metadata.PackageNotFoundError:
            continue  # an optional requirement that is not installed here
        found[canonicalize_name(name)] = dist.version
        for line in dist.requires or []:
            requirement = Requirement(line)
            if requirement.marker and not any(
                requirement.marker.evaluate(default_environment() | {"extra": extra}) for extra in (*wanted, "")
            ):
                continue
            todo.append((requirement.name, frozenset(requirement.extras)))
    found.pop(canonicalize_name(project), None)
    return found


def render(versions: dict[str, str]) -> str:
    return HEADER + "".join(f"{name}=={version}\n" for name, version in sorted(versions.items()))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="only compare with the committed file")
    parser.add_argument("--out", type=Path, default=ROOT / "constraints.txt")
    args = parser.parse_args()
    text = render(closure(PROJECT, ("test",)))
    if args.check:
        current = args.out.read_text() if args.out.is_file() else ""
        if current != text:
            print(f"{args.out} is out of date with this venv; rerun tools/freeze_constraints.py", file=sys.stderr)
            return 1
        return 0
    args.out.write_text(text)
    print(f"wrote {args.out} ({len(text.splitlines()) - HEADER.count(chr(10))} packages)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
