"""The structure the design card promises: layers without import circles, one owner per contract."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("lerobot_lang", "dataset_builders", "lerobot_policy_lang")
CLI = "lerobot_lang.cli"
POLICIES = "lerobot_lang.policies"
SHARED_POLICY_CODE = "lerobot_lang.policies.common"
SIDECAR_OWNER = REPO / "lerobot_lang" / "sidecar.py"
SIDECAR_SPELLINGS = re.compile(  # the folder anywhere; its file names as string literals or path segments
    r"meta/lerobot_lang|[\"']lerobot_lang[\"']\s*/|[\"'/](?:episodes\.jsonl|build\.json|asor\.json|episode_files)\b")


def module_files() -> dict[str, Path]:
    files = {}
    for package in PACKAGES:
        for path in sorted((REPO / package).rglob("*.py")):
            parts = list(path.relative_to(REPO).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            files[".".join(parts)] = path
    return files


def imports_of(path: Path, module: str, known: set[str]) -> set[str]:
    """Every module of ours that ``module`` imports, at the top or inside a function.

    ``from pkg import name`` counts as importing ``pkg.name`` when that is a module, else ``pkg``.
    """
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, *([base] if base else [])])
            for alias in node.names:
                found.add(f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base)
    return {name for name in found if name in known and name != module}


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    files = module_files()
    return {module: imports_of(path, module, set(files)) for module, path in files.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, out, counter = {}, {}, [], set(), [], [0]

    def visit(node):
        index[node] = low[node] = counter[0]
        counter[0] += 1
        stack.append(node)
        on_stack.add(node)
        for succ in graph[node]:
            if succ not in index:
                visit(succ)
                low[node] = min(low[node], low[succ])
            elif succ in on_stack:
                low[node] = min(low[node], index[succ])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    sys.setrecursionlimit(10_000)
    for node in graph:
        if node not in index:
            visit(node)
    return out


def test_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_circle(graph):
    assert cycles(graph) == []


def test_only_the_cli_imports_the_cli(graph):
    offenders = {m: sorted(i for i in deps if i == CLI or i.startswith(CLI + "."))
                 for m, deps in graph.items() if not (m == CLI or m.startswith(CLI + "."))}
    assert {m: d for m, d in offenders.items() if d} == {}


def test_the_bottom_layer_imports_only_itself(graph):
    bottom = {"lerobot_lang.errors", "lerobot_lang.tasks", "lerobot_lang.sidecar"}
    assert {m: sorted(graph[m] - bottom) for m in bottom if graph[m] - bottom} == {}


def test_the_library_never_imports_the_builders(graph):
    library = [m for m in graph if m.startswith("lerobot_lang") and not m.startswith(CLI)]
    assert {m: sorted(d for d in graph[m] if d.startswith("dataset_builders")) for m in library
            if any(d.startswith("dataset_builders") for d in graph[m])} == {}


def policy_of(module: str) -> str | None:
    """``lerobot_lang.policies.<type>`` for a module inside a policy package (not ``common``)."""
    parts = module.split(".")
    if len(parts) >= 3 and module.startswith(POLICIES + ".") and not module.startswith(SHARED_POLICY_CODE):
        return ".".join(parts[:3])
    return None


def test_no_policy_imports_another_policy(graph):
    crossings = {m: sorted(d for d in deps if policy_of(d) and policy_of(d) != policy_of(m))
                 for m, deps in graph.items() if policy_of(m)}
    assert {m: d for m, d in crossings.items() if d} == {}


def test_the_sidecar_paths_are_spelled_in_one_module():
    spelled = [f"{path.relative_to(REPO)}:{number}: {line.strip()}"
               for path in module_files().values() if path != SIDECAR_OWNER
               for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1)
               if SIDECAR_SPELLINGS.search(line)]
    assert spelled == []
    assert SIDECAR_SPELLINGS.search(SIDECAR_OWNER.read_text(encoding="utf-8"))


def test_help_lists_every_command():
    from lerobot_lang.cli import COMMAND_MODULES

    result = subprocess.run([str(Path(sys.executable).parent / "lerobot-lang"), "--help"], capture_output=True,
                            text=True, timeout=60, check=True)
    listed = re.findall(r"^    (\S+)\s", result.stdout, flags=re.MULTILINE)
    assert listed == list(COMMAND_MODULES)
    assert {"demo", "build", "augment", "check", "repair", "push", "viz", "bench", "a2c", "dagger", "ers",
            "detect"} == set(listed)
    assert sorted(p.stem for p in (REPO / "lerobot_lang" / "cli").glob("*.py")
                  if p.stem not in ("__init__", "parsing") and not p.stem.startswith("build_")) == sorted(listed)


@pytest.mark.parametrize(("old", "new", "flags"), [
    (["build", "asor"], ["build", "asor-raw"], ["--src", "SRC", "--out", "OUT"]),
    (["augment", "asor"], ["augment", "asor-clutter"], ["--root", "DS", "--out", "OUT"]),
])
def test_old_spellings_stay_aliases(old, new, flags):
    from lerobot_lang.cli import build_parser

    parser = build_parser()
    assert parser.parse_args([*old, *flags]).run is parser.parse_args([*new, *flags]).run


def test_help_texts_name_no_development_paths():
    texts = [path.read_text(encoding="utf-8") for path in (REPO / "lerobot_lang" / "cli").glob("*.py")]
    assert not [t for t in texts if "/work/" in t or "/root/" in t]


def test_a_failing_subprocess_inside_demo_is_one_line_and_exit_1(tmp_path, monkeypatch, capsys):
    from lerobot_lang.cli import demo, main

    real = demo.train_arguments
    monkeypatch.setattr(demo, "train_arguments", lambda *args: [*real(*args), "--policy.no_such_field=1"])
    code = main(["demo", "--out", str(tmp_path / "demo"), "--episodes", "1", "--train-steps", "1"])
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip() and not re.search(r"\[\d\d:\d\d", line)]  # no tqdm bars
    assert code == 1, err
    assert len(lines) == 1 and lines[0].startswith("lerobot-lang: error: lerobot-train failed with exit code"), err
    assert "Traceback" not in err and str(tmp_path / "demo" / "lerobot-train.log") in lines[0]
