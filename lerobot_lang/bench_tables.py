"""``lerobot-lang bench table``: one seed paper's comparison reproduced from one config file.

A table config (``configs/eval/<table>.yaml``, issue 16) names everything a comparison needs, so that
every row gets the same data, the same training budget and the same test scenes:

* ``datasets``: sim builds (``lerobot-lang build sim`` flags), their ASOR copies
  (``augment asor-clutter --sprites sim``) and merges of other datasets (``lerobot-edit-dataset``'s
  merge, then ``lerobot-lang repair``), built when missing;
* ``policies``: one recipe per row: a ``checkpoint`` to use as it is, a ``train`` recipe
  (unmodified ``lerobot-train``: a config file and/or flags, a dataset, ``steps`` or a ``minutes``
  budget of one core), or an ``a2c`` fine-tuning of another row (``lerobot-lang a2c``);
* ``columns``: column name -> bench protocol (``lerobot_lang.tasks.BENCH_PROTOCOLS``);
* ``metrics``: what each cell shows (``success``, ``recovered``, LP's ``Pick`` ..., ``nDTW``, ``SDTW``);
* ``paper``: the paper's numbers beside ours; ``order``: the rows' expected ascending order.

Each row is scored with :func:`lerobot_lang.bench.bench_lp` on the same seeded scenes (eval seed
100,000 on), and every rate carries its 95 % Wilson interval (``recovered`` counts only the episodes
a disturbance hit, and the table says how many). Every step is resumable: a dataset, checkpoint or
scored row already in ``--out`` is kept. ``ers:`` instead of ``policies`` reproduces the ERS table
(seed 001 Table 3.1) through ``lerobot-lang ers generate / train / evaluate`` (``retime_brute_force``:
the test scenes whose brute force ``ers evaluate`` re-runs, for a speed-up timed in one run).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import shutil
import subprocess
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path

from lerobot_lang.errors import InputError, SubprocessFailed, last_error_line
from lerobot_lang.metrics import difference_interval, wilson_interval
from lerobot_lang.tasks import BENCH_PROTOCOLS, BENCH_TASKS

RATE_METRICS = ("success", "recovered", "Pick", "Pour", "Seq", "Dtc", "PIn")
MEAN_METRICS = ("nDTW", "SDTW", "MAE", "Dst", "QDif")
BUILD_FLAGS = {"task": "--task", "episodes": "--episodes", "seed": "--seed", "camera_size": "--camera-size",
               "image_storage": "--image-storage", "expert_noise": "--expert-noise", "protocol": "--protocol",
               "workers": "--workers"}
ERS_FIELDS = {"train_scenes": 90, "test_scenes": 27, "trees": 200, "leaf": 20, "workers": 2, "approach_frame": "bearing",
              "scene_map": False, "retime_brute_force": 9}
SAVE_EVERY = 200  # saves of a minutes-budget run: the last one is at most this many steps before the timeout


@dataclass(frozen=True)
class DatasetRecipe:
    name: str
    build: dict = field(default_factory=dict)
    """``build sim`` fields (BUILD_FLAGS' keys), or empty for an ASOR copy."""
    augment_asor: str | None = None
    """The dataset this one is the ``augment asor-clutter`` copy of."""
    merge: tuple[str, ...] = ()
    """The datasets this one merges (lerobot-edit-dataset's merge, our sidecar repaired from theirs)."""

    @property
    def sources(self) -> tuple[str, ...]:
        """The datasets of the file this one is made from (built first)."""
        return (self.augment_asor,) if self.augment_asor is not None else self.merge


@dataclass(frozen=True)
class PolicyRecipe:
    name: str
    label: str
    checkpoint: Path | None = None
    config: Path | None = None
    dataset: str | None = None
    steps: int | None = None
    minutes: float | None = None
    args: tuple[str, ...] = ()
    a2c: dict | None = None
    """``{"policy": row, "dataset": name, ...}``: further ``lerobot-lang a2c`` flags as key: value."""


@dataclass(frozen=True)
class TableSpec:
    source: Path
    name: str
    title: str
    task: str = "pick"
    episodes: int = 100
    eval_args: tuple[str, ...] = ()
    datasets: dict[str, DatasetRecipe] = field(default_factory=dict)
    policies: dict[str, PolicyRecipe] = field(default_factory=dict)
    columns: dict[str, str] = field(default_factory=dict)
    metrics: tuple[str, ...] = ("success",)
    paper: dict = field(default_factory=dict)
    order: tuple[str, ...] = ()
    ers: dict | None = None


# ------------------------------------------------------------------ reading a config


def load_table(path: Path) -> TableSpec:
    """The table config at ``path``; every bad field raises :class:`InputError` naming the file and field."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such table config")
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise InputError(f"{path}: not valid YAML ({str(error).splitlines()[0]})") from None
    where = _Where(path)
    raw = where.mapping(raw, "the file")
    where.only(raw, "the file", {"name", "title", "task", "episodes", "eval_args", "datasets", "policies", "columns",
                                 "metrics", "paper", "order", "ers"})
    name = where.text(raw.get("name", path.stem), "name")
    task = where.text(raw.get("task", "pick"), "task")
    if task not in BENCH_TASKS:
        raise InputError(f"{path}: field 'task' must be one of {', '.join(BENCH_TASKS)}, got {task!r}")
    spec = dict(source=path, name=name, title=where.text(raw.get("title", name), "title"), task=task,
                episodes=where.count(raw.get("episodes", 100), "episodes"),
                eval_args=tuple(where.texts(raw.get("eval_args", []), "eval_args")))
    if "ers" in raw:
        if "policies" in raw or "columns" in raw:
            raise InputError(f"{path}: an 'ers' table has no 'policies' or 'columns'")
        ers = where.mapping(raw["ers"], "ers")
        where.only(ers, "ers", set(ERS_FIELDS))
        if not isinstance(ers.get("scene_map", False), bool):
            raise InputError(f"{path}: ers.scene_map must be true or false, got {ers['scene_map']!r}")
        return TableSpec(**spec, ers={**ERS_FIELDS, **ers}, paper=where.mapping(raw.get("paper", {}), "paper"))
    datasets = {key: _dataset(where, key, value) for key, value in where.mapping(raw.get("datasets", {}), "datasets").items()}
    for recipe in datasets.values():
        field_name = "augment_asor" if recipe.augment_asor is not None else "merge"
        for source in recipe.sources:
            if source not in datasets or source == recipe.name:
                raise InputError(f"{path}: field 'datasets.{recipe.name}.{field_name}' names no other dataset of the "
                                 f"file ({source!r})")
    _refuse_circles(path, datasets)
    policies = {key: _policy(where, key, value, datasets)
                for key, value in where.mapping(raw.get("policies"), "policies").items()}
    for recipe in policies.values():
        if recipe.a2c is not None and recipe.a2c["policy"] not in policies:
            raise InputError(f"{path}: field 'policies.{recipe.name}.a2c.policy' names no policy of the file")
    columns = {str(k): where.text(v, f"columns.{k}") for k, v in where.mapping(raw.get("columns"), "columns").items()}
    for column, protocol in columns.items():
        if protocol not in BENCH_PROTOCOLS:
            raise InputError(f"{path}: field 'columns.{column}' must be a bench protocol "
                             f"({', '.join(BENCH_PROTOCOLS)}), got {protocol!r}")
    metrics = tuple(where.texts(raw.get("metrics", ["success"]), "metrics"))
    unknown = sorted(set(metrics) - set(RATE_METRICS) - set(MEAN_METRICS))
    if unknown or not metrics:
        raise InputError(f"{path}: field 'metrics' must list some of {', '.join(RATE_METRICS + MEAN_METRICS)}, "
                         f"got {unknown or metrics}")
    order = tuple(where.texts(raw.get("order", []), "order"))
    if set(order) - set(policies):
        raise InputError(f"{path}: field 'order' names no policy of the file: {sorted(set(order) - set(policies))}")
    return TableSpec(**spec, datasets=datasets, policies=policies, columns=columns, metrics=metrics,
                     paper=where.mapping(raw.get("paper", {}), "paper"), order=order)


class _Where:
    """Field checks that name the file and the field."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, field_name: str, wanted: str, value) -> InputError:
        return InputError(f"{self.path}: field '{field_name}' must be {wanted}, got {value!r}")

    def mapping(self, value, name: str) -> dict:
        if not isinstance(value, dict) or (not value and name in ("policies", "columns")):
            raise self.fail(name, "a non-empty mapping" if name in ("policies", "columns") else "a mapping", value)
        return value

    def only(self, value: dict, name: str, known: set[str]) -> None:
        extra = sorted(set(map(str, value)) - known)
        if extra:
            raise InputError(f"{self.path}: unknown field(s) {extra} in {name}; known: {', '.join(sorted(known))}")

    def text(self, value, name: str) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.fail(name, "a non-empty string", value)
        return value

    def texts(self, value, name: str) -> list[str]:
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self.fail(name, "a list of strings", value)
        return value

    def count(self, value, name: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise self.fail(name, "a positive integer", value)
        return value

    def budget(self, value, name: str) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
            raise self.fail(name, "a positive number", value)
        return float(value)


def _refuse_circles(path: Path, datasets: dict[str, DatasetRecipe]) -> None:
    """Every dataset must be made from datasets that are not, in turn, made from it."""
    def walk(name: str, chain: tuple[str, ...]) -> None:
        if name in chain:
            raise InputError(f"{path}: field 'datasets': {' -> '.join((*chain, name))} make a circle")
        for source in datasets[name].sources:
            walk(source, (*chain, name))

    for name in datasets:
        walk(name, ())


def _dataset(where: _Where, name: str, value) -> DatasetRecipe:
    value = where.mapping(value, f"datasets.{name}")
    if "augment_asor" in value:
        where.only(value, f"datasets.{name}", {"augment_asor"})
        return DatasetRecipe(name, augment_asor=where.text(value["augment_asor"], f"datasets.{name}.augment_asor"))
    if "merge" in value:
        where.only(value, f"datasets.{name}", {"merge"})
        merged = where.texts(value["merge"], f"datasets.{name}.merge")
        if len(merged) < 2 or len(set(merged)) != len(merged):
            raise where.fail(f"datasets.{name}.merge", "a list of two or more different datasets", merged)
        return DatasetRecipe(name, merge=tuple(merged))
    where.only(value, f"datasets.{name}", set(BUILD_FLAGS))
    for key in ("task", "episodes"):
        if key not in value:
            raise InputError(f"{where.path}: field 'datasets.{name}.{key}' is missing")
    return DatasetRecipe(name, build=dict(value))


def _policy(where: _Where, name: str, value, datasets: dict[str, DatasetRecipe]) -> PolicyRecipe:
    prefix = f"policies.{name}"
    value = where.mapping(value, prefix)
    where.only(value, prefix, {"label", "checkpoint", "config", "dataset", "steps", "minutes", "args", "a2c"})
    label = where.text(value.get("label", name), f"{prefix}.label")
    kinds = [key for key in ("checkpoint", "dataset", "a2c") if key in value]
    if len(kinds) != 1:
        raise InputError(f"{where.path}: {prefix} needs exactly one of 'checkpoint', 'dataset' (a training recipe) "
                         f"or 'a2c', got {kinds or 'none'}")
    if "checkpoint" in value:
        return PolicyRecipe(name, label, checkpoint=Path(where.text(value["checkpoint"], f"{prefix}.checkpoint")))
    if "a2c" in value:
        a2c = where.mapping(value["a2c"], f"{prefix}.a2c")
        for key in ("policy", "dataset"):
            where.text(a2c.get(key), f"{prefix}.a2c.{key}")
        if a2c["dataset"] not in datasets:
            raise InputError(f"{where.path}: field '{prefix}.a2c.dataset' names no dataset of the file")
        return PolicyRecipe(name, label, a2c=dict(a2c))
    dataset = where.text(value["dataset"], f"{prefix}.dataset")
    if dataset not in datasets:
        raise InputError(f"{where.path}: field '{prefix}.dataset' names no dataset of the file ({dataset!r})")
    if ("steps" in value) == ("minutes" in value):
        raise InputError(f"{where.path}: {prefix} needs exactly one of 'steps' or 'minutes'")
    args = tuple(where.texts(value.get("args", []), f"{prefix}.args"))
    config = Path(where.text(value["config"], f"{prefix}.config")) if "config" in value else None
    if config is None and not any(a.startswith("--policy.type=") for a in args):
        raise InputError(f"{where.path}: {prefix} needs a 'config' or a --policy.type= in 'args'")
    return PolicyRecipe(name, label, config=config, dataset=dataset, args=args,
                        steps=where.count(value["steps"], f"{prefix}.steps") if "steps" in value else None,
                        minutes=where.budget(value["minutes"], f"{prefix}.minutes") if "minutes" in value else None)


# ------------------------------------------------------------------ running it


def _bin(name: str) -> str:
    return str(Path(sys.executable).parent / name)


def _run(cmd: list[str], log: Path, what: str, timeout_s: float | None = None) -> None:
    """Run ``cmd`` with its output in ``log``; a timeout is the end of a budget, not a failure."""
    log.parent.mkdir(parents=True, exist_ok=True)
    with log.open("w") as handle:
        try:
            result = subprocess.run(cmd, stdout=handle, stderr=subprocess.STDOUT, text=True, timeout=timeout_s, check=False)
        except subprocess.TimeoutExpired:
            return
    if result.returncode != 0:
        raise SubprocessFailed(what, result.returncode, log, last_error_line(log.read_text()))


def dataset_folder(spec: TableSpec, name: str) -> str:
    """``<name>-<hash of its recipe>``: tables that share a recipe share its build; a changed recipe is a new one."""
    recipe = spec.datasets[name]
    if recipe.augment_asor is not None:
        key = {"augment_asor": dataset_folder(spec, recipe.augment_asor)}
    elif recipe.merge:
        key = {"merge": [dataset_folder(spec, source) for source in recipe.merge]}
    else:
        key = {k: str(v) for k, v in sorted(recipe.build.items()) if k != "workers"}
    return f"{name}-{hashlib.sha1(json.dumps(key, sort_keys=True).encode()).hexdigest()[:8]}"


def ensure_datasets(spec: TableSpec, root: Path) -> dict[str, Path]:
    """Build each dataset of ``spec`` under ``root`` that is not there yet (its sources first); name -> path."""
    paths = {name: root / dataset_folder(spec, name) for name in spec.datasets}
    done: set[str] = set()

    def ensure(name: str) -> None:  # load_table refused circles
        if name in done:
            return
        recipe = spec.datasets[name]
        for source in recipe.sources:
            ensure(source)
        if not (paths[name] / "meta" / "info.json").is_file():
            log = root / "logs" / f"{paths[name].name}.log"
            if recipe.merge:
                _merge(paths[name], [paths[source] for source in recipe.merge], log, f"dataset {name}")
            else:
                _run(_dataset_command(recipe, paths), log, f"dataset {name}")
        done.add(name)

    for name in spec.datasets:
        ensure(name)
    return paths


def _dataset_command(recipe: DatasetRecipe, paths: dict[str, Path]) -> list[str]:
    if recipe.augment_asor is not None:
        return [_bin("lerobot-lang"), "augment", "asor-clutter", "--root", str(paths[recipe.augment_asor]),
                "--out", str(paths[recipe.name]), "--sprites", "sim", "--seed", "0"]
    flags = [str(part) for key, value in recipe.build.items() for part in (BUILD_FLAGS[key], value)]
    return [_bin("lerobot-lang"), "build", "sim", *flags, "--out", str(paths[recipe.name])]


def _merge(out: Path, sources: list[Path], log: Path, what: str) -> None:
    """lerobot-edit-dataset's merge of ``sources`` and ``lerobot-lang repair`` of our sidecar, in a hidden
    folder beside ``out`` renamed to ``out`` when both succeed (a killed merge leaves no half dataset)."""
    partial = out.with_name(f".{out.name}.partial")
    shutil.rmtree(partial, ignore_errors=True)
    names = [f"local/{source.name}" for source in sources]
    _run([_bin("lerobot-edit-dataset"), f"--new_repo_id=local/{out.name}", f"--new_root={partial}",
          "--operation.type=merge", f"--operation.repo_ids={json.dumps(names)}",
          f"--operation.roots={json.dumps([str(s) for s in sources])}"], log, what)
    _run([_bin("lerobot-lang"), "repair", "--root", str(partial),
          *(part for source in sources for part in ("--from", str(source)))], log.with_suffix(".repair.log"), what)
    partial.rename(out)


def last_checkpoint(run_dir: Path) -> Path | None:
    model = run_dir / "checkpoints" / "last" / "pretrained_model"
    return model if (model / "config.json").is_file() else None


TRAINED_MARK = "trained"
"""The file a row's run folder gets once its training ended (its steps done or its minutes spent)."""


def trained_checkpoint(run_dir: Path) -> Path | None:
    """The row's checkpoint if its training ended, else None: a minutes-budget run killed part-way
    (Ctrl-C, a lost machine) has saved every ``SAVE_EVERY`` steps, and its last save is part of a
    budget, not the row. Rows trained before :data:`TRAINED_MARK` existed count as ended when only
    their last checkpoint is left (``drop_earlier_checkpoints`` runs after a budget ends)."""
    model = last_checkpoint(run_dir)
    if model is None or (run_dir / TRAINED_MARK).is_file():
        return model
    saves = [f for f in (run_dir / "checkpoints").iterdir() if f.is_dir() and not f.is_symlink()]
    return model if len(saves) == 1 else None


def train_command(recipe: PolicyRecipe, data: Path, run_dir: Path) -> list[str]:
    steps = recipe.steps if recipe.steps is not None else 10_000_000  # a minutes budget ends at its timeout
    save = recipe.steps if recipe.steps is not None else SAVE_EVERY
    return [_bin("lerobot-train"), *([f"--config_path={recipe.config}"] if recipe.config else []),
            f"--dataset.repo_id=local/{data.name}", f"--dataset.root={data}", "--dataset.video_backend=frame_cache",
            f"--steps={steps}", f"--save_freq={save}", "--env_eval_freq=0", "--seed=1000", f"--output_dir={run_dir}",
            *recipe.args]


def ensure_policy(recipe: PolicyRecipe, datasets: dict[str, Path], checkpoints: dict[str, Path], root: Path) -> Path:
    """The row's checkpoint: given, trained under ``root/<name>`` or fine-tuned there with A2C."""
    if recipe.checkpoint is not None:
        if not (recipe.checkpoint / "config.json").is_file():
            raise InputError(f"policies.{recipe.name}.checkpoint: {recipe.checkpoint} is not a pretrained_model folder")
        return recipe.checkpoint
    run_dir = root / recipe.name
    if recipe.a2c is not None:
        model = run_dir / "pretrained_model"
        if not (model / "config.json").is_file():
            extra = [part for key, value in recipe.a2c.items() if key not in ("policy", "dataset")
                     for part in (f"--{key.replace('_', '-')}", str(value))]
            _run([_bin("lerobot-lang"), "a2c", "--policy", str(checkpoints[recipe.a2c["policy"]]),
                  "--dataset", str(datasets[recipe.a2c["dataset"]]), "--out", str(run_dir), "--overwrite",
                  "--eval-episodes", "0", *extra], root / "logs" / f"{recipe.name}.log", f"a2c {recipe.name}")
        return model
    model = trained_checkpoint(run_dir)
    if model is None:  # never trained, or killed part-way: the row starts again
        shutil.rmtree(run_dir, ignore_errors=True)
        timeout = recipe.minutes * 60 if recipe.minutes is not None else None
        _run(train_command(recipe, datasets[recipe.dataset], run_dir), root / "logs" / f"{recipe.name}.log",
             f"lerobot-train {recipe.name}", timeout)
        model = last_checkpoint(run_dir)
        if model is None:
            raise SubprocessFailed(f"lerobot-train {recipe.name}", 0, root / "logs" / f"{recipe.name}.log",
                                   "no checkpoint saved within the budget (raise 'minutes')")
        drop_earlier_checkpoints(run_dir)
        (run_dir / TRAINED_MARK).write_text(f"{recipe.name}: training ended\n")
    return model


def drop_earlier_checkpoints(run_dir: Path) -> None:
    """Remove every checkpoint but the one ``checkpoints/last`` points to: a minutes-budget row saves
    every ``SAVE_EVERY`` steps (a 45-minute FCVN row left 880 MB of them) and the table reads the last."""
    checkpoints = run_dir / "checkpoints"
    kept = (checkpoints / "last").resolve()
    for folder in checkpoints.iterdir():
        if folder.is_dir() and not folder.is_symlink() and folder.resolve() != kept:
            shutil.rmtree(folder)


def scored_tables(spec: TableSpec, out: Path, episodes: int) -> dict[str, dict] | None:
    """A row's saved bench_lp tables in ``out`` when every column's protocol has ``episodes``, else None."""
    saved = out / "results.json"
    if not saved.is_file():
        return None
    tables = json.loads(saved.read_text())["protocols"]
    complete = all(tables.get(p, {}).get("episodes") == episodes for p in dict.fromkeys(spec.columns.values()))
    return tables if complete else None


def score_policy(spec: TableSpec, name: str, checkpoint: Path, out: Path, episodes: int) -> dict[str, dict]:
    """bench_lp's table of each column's protocol for one row, kept in ``out`` and reused when complete."""
    from lerobot_lang.bench import bench_lp

    protocols = list(dict.fromkeys(spec.columns.values()))
    if (tables := scored_tables(spec, out, episodes)) is not None:
        return tables
    out.mkdir(parents=True, exist_ok=True)
    command = f"lerobot-lang bench table {spec.source} (row {name})"
    return bench_lp(checkpoint, out, protocols, spec.task, episodes, 1, list(spec.eval_args), command=command)


def cell(table: dict, metric: str) -> dict:
    """One cell: the metric's value; for a rate its count basis and 95 % Wilson interval."""
    value = table.get(metric, math.nan)
    value = math.nan if value is None else float(value)
    if metric not in RATE_METRICS:
        return {"value": value}
    n = table["episodes"] if metric != "recovered" else round(table["disturbed"] * table["episodes"])
    if n == 0 or math.isnan(value):
        return {"value": value, "n": n}
    low, high = wilson_interval(round(value * n), n)
    return {"value": value, "n": n, "low": low, "high": high}


def ordering(spec: TableSpec, cells: dict, metric: str) -> dict[str, dict]:
    """Per column: whether the rows' point estimates rise in ``spec.order``, and whether each step's
    95 % intervals are apart (the lower row's high end below the next row's low end)."""
    if len(spec.order) < 2:
        return {}
    result = {}
    for column in spec.columns:
        values = [cells[row][column][metric] for row in spec.order]
        steps = list(itertools.pairwise(values))
        result[column] = {"rises": all(a["value"] < b["value"] for a, b in steps),
                          "separated": all(a.get("high", math.nan) < b.get("low", math.nan) for a, b in steps),
                          "steps": [_step_difference(a, b) for a, b in steps]}
    return result


def _step_difference(a: dict, b: dict) -> dict:
    """The rise from cell ``a`` to cell ``b`` with its 95 % interval (Newcombe's, from the two Wilson
    intervals), when both are rates with episodes."""
    if not a.get("n") or not b.get("n") or math.isnan(a["value"]) or math.isnan(b["value"]):
        return {"value": b["value"] - a["value"]}
    d, low, high = difference_interval(round(a["value"] * a["n"]), a["n"], round(b["value"] * b["n"]), b["n"])
    return {"value": d, "low": low, "high": high}


def run_table(spec: TableSpec, out: Path, episodes: int | None = None, data_root: Path | None = None,
              rows: list[str] | None = None, scored_only: bool = False) -> dict | None:
    """Build (under ``data_root``, default ``out/../data``, shared by tables), train, score and tabulate
    ``spec`` under ``out``; returns what ``table.json`` holds. With ``rows``, only those rows (and the
    rows they fine-tune) are trained and scored, e.g. one per core or machine, and no table is written
    (None); a later run without ``rows`` reuses them. ``scored_only`` builds, trains and scores nothing:
    it tabulates the rows already scored under ``out`` and names the others as not run."""
    if spec.ers is not None:
        return run_ers_table(spec, out)
    if scored_only:
        return tabulate_scored_rows(spec, out, episodes or spec.episodes)
    from tqdm import tqdm

    unknown = sorted(set(rows or []) - set(spec.policies))
    if unknown:
        raise InputError(f"--rows: {unknown} not in {spec.source} (rows: {', '.join(spec.policies)})")
    wanted = _with_dependencies(spec, rows) if rows else list(spec.policies)
    episodes = episodes or spec.episodes
    datasets = ensure_datasets(spec, data_root or out.parent / "data")
    checkpoints: dict[str, Path] = {}
    for name, recipe in tqdm([item for item in _a2c_last(spec.policies) if item[0] in wanted], desc="policies",
                             unit="policy"):
        checkpoints[name] = ensure_policy(recipe, datasets, checkpoints, out / "train")
    if rows:
        for name in tqdm(rows, desc="scoring", unit="policy"):
            score_policy(spec, name, checkpoints[name], out / "eval" / name, episodes)
        return None
    tables = {name: score_policy(spec, name, checkpoints[name], out / "eval" / name, episodes)
              for name in tqdm(spec.policies, desc="scoring", unit="policy")}
    report = _report(spec, episodes, checkpoints, tables)
    write_table(report, out, spec)
    return report


def tabulate_scored_rows(spec: TableSpec, out: Path, episodes: int) -> dict:
    """The table of the rows already scored under ``out`` (``bench table --scored-only``), the others named."""
    tables = {name: t for name in spec.policies if (t := scored_tables(spec, out / "eval" / name, episodes))}
    if not tables:
        raise InputError(f"{out / 'eval'}: no row of {spec.source} is scored with {episodes} episodes yet")
    view = replace(spec, policies={n: r for n, r in spec.policies.items() if n in tables},
                   order=tuple(r for r in spec.order if r in tables))
    checkpoints = {name: spec.policies[name].checkpoint or last_checkpoint(out / "train" / name) for name in tables}
    report = _report(view, episodes, checkpoints, tables) | {"not_run": [n for n in spec.policies if n not in tables]}
    write_table(report, out, view)
    return report


def _report(spec: TableSpec, episodes: int, checkpoints: dict[str, Path | None], tables: dict[str, dict]) -> dict:
    """What ``table.json`` holds: every row's cells (from its bench_lp tables) and the ordering verdicts."""
    cells = {name: {column: {metric: cell(tables[name][protocol], metric) for metric in spec.metrics}
                    | {"disturbed_episodes": round(tables[name][protocol]["disturbed"] * tables[name][protocol]["episodes"])}
                    for column, protocol in spec.columns.items()}
             for name in spec.policies}
    return {"table": spec.name, "title": spec.title, "config": str(spec.source), "task": spec.task,
            "episodes": episodes, "eval_seed": 100_000, "columns": spec.columns, "metrics": list(spec.metrics),
            "checkpoints": {name: str(path) for name, path in checkpoints.items()},
            "cells": cells, "paper": spec.paper, "ordering": ordering(spec, cells, spec.metrics[0])}


def _with_dependencies(spec: TableSpec, rows: list[str]) -> list[str]:
    """``rows`` and the rows their A2C recipes fine-tune."""
    return sorted({*rows, *(spec.policies[r].a2c["policy"] for r in rows if spec.policies[r].a2c is not None)})


def _a2c_last(policies: dict[str, PolicyRecipe]) -> list[tuple[str, PolicyRecipe]]:
    """Rows in file order, A2C rows after the rows they fine-tune."""
    return sorted(policies.items(), key=lambda item: item[1].a2c is not None)


def _fmt_cell(c: dict) -> str:
    value = c["value"]
    if math.isnan(value):
        return "–" if "n" not in c or c["n"] else "– (0 ep.)"
    if "low" in c:
        return f"{value:.2f} [{c['low']:.2f}, {c['high']:.2f}]"
    return f"{value:.3f}"


def _fmt_change(step: dict) -> str:
    if "low" not in step:
        return f"{step['value']:+.2f}"
    return f"{step['value']:+.2f} [{step['low']:+.2f}, {step['high']:+.2f}] (Newcombe)"


def markdown(report: dict, spec: TableSpec) -> str:
    header = ["row"]
    for column in spec.columns:
        header += [f"{column}: {metric}" for metric in spec.metrics]
        if "recovered" in spec.metrics:
            header.append(f"{column}: episodes hit")
        if spec.paper:
            header.append(f"{column}: paper")
    lines = [f"**{spec.title}**: `lerobot-lang bench table --config {spec.source}`; {report['episodes']} episodes "
             f"per cell (task {spec.task}, eval seeds {report['eval_seed']}..), 95 % Wilson intervals in brackets.", "",
             "| " + " | ".join(header) + " |", "|---|" + "---:|" * (len(header) - 1)]
    for name, recipe in spec.policies.items():
        row = [recipe.label]
        for column in spec.columns:
            row += [_fmt_cell(report["cells"][name][column][metric]) for metric in spec.metrics]
            if "recovered" in spec.metrics:
                row.append(str(report["cells"][name][column]["disturbed_episodes"]))
            if spec.paper:
                paper = spec.paper.get(name, {}).get(column)
                row.append("–" if paper is None else str(paper))
        lines.append("| " + " | ".join(row) + " |")
    for column, verdict in report["ordering"].items():
        lines.append(f"\nOrdering {' < '.join(spec.policies[r].label for r in spec.order)} in '{column}' "
                     f"({spec.metrics[0]}): point estimates {'rise' if verdict['rises'] else 'do not rise'}; "
                     f"95 % intervals {'apart' if verdict['separated'] else 'overlap'}; each step's change "
                     + ", ".join(_fmt_change(step) for step in verdict.get("steps", [])) + ".")
    if report.get("not_run"):
        lines.append(f"\nNot run yet (`--scored-only` tabulated the scored rows): {', '.join(report['not_run'])}.")
    return "\n".join(lines) + "\n"


def write_table(report: dict, out: Path, spec: TableSpec) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "table.json").write_text(json.dumps(report, indent=1, default=float))
    (out / "table.md").write_text(markdown(report, spec))


# ------------------------------------------------------------------ the ERS table (seed 001 Table 3.1)


def run_ers_table(spec: TableSpec, out: Path) -> dict:
    """Labels for training and test scenes, the estimator, and Table 3.1 on the test scenes."""
    e = spec.ers
    ers = [_bin("lerobot-lang"), "ers"]
    cache = out / "cache"
    for split, scenes, seed in (("train", e["train_scenes"], 0), ("test", e["test_scenes"], 100_000)):
        _run([*ers, "generate", "--out", str(out / split), "--scenes", str(scenes), "--seed", str(seed),
              "--workers", str(e["workers"]), "--approach-frame", str(e["approach_frame"]), "--cache", str(cache)],
             out / "logs" / f"generate_{split}.log", f"ers generate ({split})")
    features = "_map" if e["scene_map"] else ""
    model = out / f"model_scenes{e['train_scenes']}_trees{e['trees']}_leaf{e['leaf']}{features}_ring.skops"  # a changed forest, training set or feature set is a new model
    if not model.is_file():
        _run([*ers, "train", "--data", str(out / "train"), "--min-samples-leaf", str(e["leaf"]), "--trees",
              str(e["trees"]), "--out", str(model), *(["--scene-map"] if e["scene_map"] else [])],
             out / "logs" / "train.log", "ers train")
    evaluation = out / f"eval_{model.stem}"
    _run([*ers, "evaluate", "--data", str(out / "test"), "--model", str(model), "--out", str(evaluation),
          "--cache", str(cache), "--retime-brute-force", str(e["retime_brute_force"])],
         out / "logs" / "evaluate.log", "ers evaluate")
    report = {"table": spec.name, "title": spec.title, "config": str(spec.source), "ers": e, "paper": spec.paper,
              "evaluation": json.loads((evaluation / "report.json").read_text())}
    (out / "table.json").write_text(json.dumps(report, indent=1, default=float))
    (out / "table.md").write_text(f"**{spec.title}**: `lerobot-lang bench table --config {spec.source}`\n\n"
                                  + (evaluation / "table.md").read_text())
    return report
