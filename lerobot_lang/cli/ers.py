"""``lerobot-lang ers generate|train|evaluate|plot``: the ease-of-reach score (seed 001, ch. 3).

Heavy imports (mujoco, mink, ompl, sklearn, matplotlib, rerun) happen inside the run functions,
so ``--help`` answers at once.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from lerobot_lang.errors import InputError

DEFAULT_CACHE = Path("outputs/ers/cache")

EPILOG_GENERATE = """examples:
  lerobot-lang ers generate --out outputs/ers/train --scenes 100 --seed 0
  lerobot-lang ers generate --out outputs/ers/test --scenes 45 --seed 100000 --workers 2
  lerobot-lang ers generate --out /tmp/ers_tiny --scenes 3 --grid 4 --azimuths 4 --plan-time 0.05 --scene-plan-time 0.05

Labels are stored one atomic file per scene (<out>/scenes/scene_NNNNN.npz); running the same
command again after an interruption labels only the missing scenes. The empty-scene table (IK
solutions and obstacle-free paths, shared by all scenes with the same grid/approaches/plan time)
is cached in --cache."""

EPILOG_TRAIN = """examples:
  lerobot-lang ers train --data outputs/ers/train --out outputs/ers/model.skops
  lerobot-lang ers train --data outputs/ers/train outputs/ers/more --trees 200 --out outputs/ers/model.skops
  lerobot-lang ers train --data outputs/ers/train --with-empty-ers --out outputs/ers/model6.skops
  lerobot-lang ers train --data outputs/ers/train --scene-map --trees 15 --min-samples-leaf 10 --out outputs/ers/map.skops

--scene-map (ours, not the seed's) adds 96 features: where the clutter stands round the cup and the
base, in the frame of the base's line to the cup (lerobot_lang/ers/features.py); benchmarks/RESULTS.md
gives its ARE beside the seed's five on the same scenes. The trees learn only the grid points where
some training scene has ERS > 0 (the obstacle-free ring: clutter only removes grasps); the model
stores them and estimates 0 everywhere else."""

EPILOG_EVALUATE = """examples:
  lerobot-lang ers evaluate --data outputs/ers/test --model outputs/ers/model.skops --out outputs/ers/eval
  lerobot-lang ers evaluate --data outputs/ers/test --model outputs/ers/model.skops --out outputs/ers/eval2 --cache outputs/ers/cache --retime-brute-force 9

Writes <out>/report.json (per scene and per obstacle count) and <out>/table.md (Table 3.1's shape).
The speed-up divides the brute-force seconds each label stored when it was made by the estimator's
seconds now; --retime-brute-force N adds one with both timed in this run, on N scenes."""

EPILOG_PLOT = """examples:
  lerobot-lang ers plot --data outputs/ers/test --model outputs/ers/model.skops --out outputs/ers/plots
  lerobot-lang ers plot --data outputs/ers/test --scenes 2 5 --out outputs/ers/plots --rrd

Writes ring.png (the empty-scene ERS, like Fig. 3.3) and, per scene, scene_NNNNN.png with the
brute-force and (with --model) the estimated ERS heat maps under the scene (like Fig. 3.5);
--rrd adds a rerun recording ers.rrd with the scenes, the grid and the heat maps."""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    ers = subparsers.add_parser("ers", help="ease-of-reach score: brute-force labels, estimator, evaluation, plots",
                                description="Ease-of-reach score (Abolghasemi, ch. 3): where to put a mobile "
                                            "base so that the arm can grasp a cup among obstacles.")
    commands = ers.add_subparsers(dest="ers_command", required=True, metavar="STEP")
    fmt = argparse.RawDescriptionHelpFormatter

    gen = commands.add_parser("generate", help="brute-force CDGT / ERS labels for seeded scenes (resumable)",
                              description="Brute-force ERS (mink IK + OMPL RRT-Connect) on a grid of base "
                                          "positions for seeded scenes with 1-9 obstacles.",
                              epilog=EPILOG_GENERATE, formatter_class=fmt)
    gen.add_argument("--out", type=Path, required=True, help="generation folder (created; resumed if present)")
    gen.add_argument("--scenes", type=int, default=100, help="number of scenes (default 100, the seed's count)")
    gen.add_argument("--seed", type=int, default=0, help="scene i uses seed SEED + i (default 0)")
    gen.add_argument("--grid", type=int, default=20, help="grid points per side (default 20)")
    gen.add_argument("--grid-half", type=float, default=1.0, help="grid half-extent in m (default 1.0)")
    gen.add_argument("--azimuths", type=int, default=8, help="approaches per elevation ring (default 8: 17 in all)")
    gen.add_argument("--approach-frame", choices=("bearing", "world"), default="bearing",
                     help="where each ring of approaches starts: 'bearing' (default: on the line from the base "
                          "to the cup, so every base position sees the same approaches relative to it) or "
                          "'world' (at +x everywhere; labels made before 2026-12-23)")
    gen.add_argument("--plan-time", type=float, default=0.5,
                     help="RRT-Connect seconds per problem in the empty scene, computed once (default 0.5)")
    gen.add_argument("--scene-plan-time", type=float, default=0.1,
                     help="RRT-Connect seconds per problem in a scene with obstacles (default 0.1)")
    gen.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    gen.add_argument("--cache", type=Path, default=DEFAULT_CACHE, help=f"empty-scene table cache (default {DEFAULT_CACHE})")
    gen.set_defaults(run=run_generate)

    train = commands.add_parser("train", help="fit the bagged regression trees on generated labels",
                                description="Fit 200 bagged CART regression trees (L1, L2, theta, L3, force "
                                            "field -> ERS) and save them with skops.",
                                epilog=EPILOG_TRAIN, formatter_class=fmt)
    train.add_argument("--data", type=Path, nargs="+", required=True, help="generation folder(s)")
    train.add_argument("--out", type=Path, required=True, help="model file (.skops)")
    train.add_argument("--trees", type=int, default=200, help="number of trees (default 200)")
    train.add_argument("--min-samples-leaf", type=int, default=1,
                       help="smallest leaf of each tree (default 1: fully grown CART trees)")
    train.add_argument("--seed", type=int, default=0, help="bagging seed")
    train.add_argument("--with-empty-ers", action="store_true",
                       help="add a sixth feature: the cached obstacle-free ERS of the point (the seed's stored map)")
    train.add_argument("--scene-map", action="store_true",
                       help="add 96 features of where the clutter stands round the cup and the base (ours, not the seed's)")
    train.add_argument("--cache", type=Path, default=DEFAULT_CACHE, help="empty-scene table cache (for --with-empty-ers)")
    train.set_defaults(run=run_train)

    ev = commands.add_parser("evaluate", help="ARE per obstacle count, error types, timing, chosen position",
                             description="Compare the estimator with brute-force labels of test scenes.",
                             epilog=EPILOG_EVALUATE, formatter_class=fmt)
    ev.add_argument("--data", type=Path, required=True, help="generation folder of test scenes")
    ev.add_argument("--model", type=Path, required=True, help="model file written by 'ers train'")
    ev.add_argument("--out", type=Path, required=True, help="output folder")
    ev.add_argument("--zero-below", type=float, default=0.5,
                    help="report ERS_est below this many ERS steps (1 / max CDGT) as 0; 0 = raw (default 0.5)")
    ev.add_argument("--cache", type=Path, default=DEFAULT_CACHE,
                    help="empty-scene table cache (models with ERS_empty, and --retime-brute-force)")
    ev.add_argument("--retime-brute-force", type=int, default=0, metavar="N",
                    help="after the estimator, re-run the brute force on N test scenes spread over the folder, in "
                         "this process, and report the speed-up of one run beside the labels' own times (default 0)")
    ev.set_defaults(run=run_evaluate)

    plot = commands.add_parser("plot", help="heat maps of brute-force vs estimated ERS (PNG, optional .rrd)",
                               description="Heat maps of ERS under the scene, like the seed's Figs. 3.3 and 3.5.",
                               epilog=EPILOG_PLOT, formatter_class=fmt)
    plot.add_argument("--data", type=Path, required=True, help="generation folder")
    plot.add_argument("--model", type=Path, default=None, help="model file: adds the estimated heat map")
    plot.add_argument("--scenes", type=int, nargs="*", default=None, help="scene indices (default: the first 4)")
    plot.add_argument("--out", type=Path, required=True, help="output folder")
    plot.add_argument("--rrd", action="store_true", help="also write ers.rrd (rerun)")
    plot.add_argument("--cache", type=Path, default=DEFAULT_CACHE, help="empty-scene table cache (for ring.png)")
    plot.set_defaults(run=run_plot)


def _check_positive(args, *names: str) -> None:
    for name in names:
        if getattr(args, name) <= 0:
            raise InputError(f"--{name.replace('_', '-')} must be > 0, got {getattr(args, name)}")


def _require_generation(folder: Path) -> None:
    if not (folder / "generation.json").is_file():
        raise InputError(f"{folder} is not an 'ers generate' folder (no generation.json)")
    if not any((folder / "scenes").glob("scene_*.npz")):
        raise InputError(f"{folder}/scenes holds no labelled scene yet (run 'ers generate')")


def _require_model(path: Path) -> None:
    if not path.is_file():
        raise InputError(f"--model {path} does not exist")


def run_generate(args) -> int:
    _check_positive(args, "scenes", "grid", "grid_half", "azimuths", "plan_time", "scene_plan_time", "workers")
    if args.out.exists() and not args.out.is_dir():
        raise InputError(f"--out {args.out} exists and is not a directory")
    from lerobot_lang.ers.cdgt import ErsConfig
    from lerobot_lang.ers.dataset import GenerationMismatch, generate, load_labels

    config = ErsConfig(grid_n=args.grid, grid_half=args.grid_half, n_azimuth=args.azimuths, plan_time=args.plan_time,
                       scene_plan_time=args.scene_plan_time, approach_frame=args.approach_frame)
    try:
        done = generate(args.out, args.scenes, args.seed, config, args.cache, workers=args.workers)
    except GenerationMismatch as error:
        raise InputError(error) from error
    labels = [lab for lab in load_labels(args.out) if lab.index < args.scenes]
    seconds = [lab.seconds for lab in labels]
    print(f"labelled {len(done)} new scene(s); {len(labels)} in {args.out}; "
          f"brute force {sum(seconds) / max(1, len(seconds)):.2f} s/scene on average")
    return 0


def _empty_ers(config, cache: Path, names: tuple[str, ...]):
    from lerobot_lang.ers.dataset import cached_empty_ers
    from lerobot_lang.ers.features import EMPTY_ERS

    if EMPTY_ERS not in names:
        return None
    empty = cached_empty_ers(config, cache)
    if empty is None:
        raise InputError(f"--cache {cache} holds no empty-scene table empty_{config.key()}.npz (needed by ERS_empty)")
    return empty


def _cached_table(config, cache: Path):
    from lerobot_lang.ers.dataset import grasp_table

    path = Path(cache) / f"empty_{config.key()}.npz"
    if not path.is_file():
        raise InputError(f"--cache {cache} holds no empty-scene table {path.name} (needed by --retime-brute-force; "
                         "'ers generate' with the same --cache writes it)")
    return grasp_table(config, cache)


def _features_and_labels(folders: list[Path], names: tuple[str, ...], cache: Path):
    import numpy as np

    from lerobot_lang.ers.dataset import load_generation_config, load_labels
    from lerobot_lang.ers.features import feature_matrix
    from lerobot_lang.ers.scene import grid_points

    xs, ys, max_cdgt, configs = [], [], set(), set()
    for folder in folders:
        config, _ = load_generation_config(folder)
        configs.add((config.grid_n, config.grid_half, config.n_azimuth, config.approach_frame))
        points = grid_points(config.grid_n, config.grid_half)
        empty = _empty_ers(config, cache, names)
        for label in load_labels(folder):
            xs.append(feature_matrix(names, label.scene, points, empty))
            ys.append(label.ers)
            max_cdgt.add(label.max_empty_cdgt)
    if len(configs) > 1 or len(max_cdgt) > 1:
        raise InputError(f"--data folders use different grids/approaches: {sorted(configs)}")
    return np.vstack(xs), np.concatenate(ys), max_cdgt.pop(), len(xs), len(points)


def run_train(args) -> int:
    _check_positive(args, "trees", "min_samples_leaf")
    for folder in args.data:
        _require_generation(folder)
    import time

    from tqdm import tqdm

    from lerobot_lang.ers.estimator import ErsEstimator
    from lerobot_lang.ers.features import EMPTY_ERS, FEATURES, SCENE_MAP

    if args.with_empty_ers and args.scene_map:
        raise InputError("--with-empty-ers and --scene-map are two different feature sets: pick one")
    names = (*FEATURES, EMPTY_ERS) if args.with_empty_ers else (*FEATURES, *SCENE_MAP) if args.scene_map else FEATURES
    x, y, max_cdgt, n_scenes, n_points = _features_and_labels(args.data, names, args.cache)
    start = time.perf_counter()
    with tqdm(total=1, desc=f"fitting {args.trees} trees on the reachable points of {n_scenes} scenes", unit="fit") as bar:
        estimator = ErsEstimator(max_cdgt, n_trees=args.trees, seed=args.seed, n_jobs=1,
                                 min_samples_leaf=args.min_samples_leaf, feature_names=names).fit_ring(x, y, n_points)
        bar.update(1)
    estimator.save(args.out)
    described = ", ".join(FEATURES) + (f" + the {len(SCENE_MAP)}-feature scene map" if args.scene_map else
                                       f", {EMPTY_ERS}" if args.with_empty_ers else "")
    print(f"trained on {estimator.n_train} samples ({n_scenes} scenes x the {int(estimator.reachable.sum())} of "
          f"{n_points} grid points with ERS > 0 in some scene; features {described}) "
          f"in {time.perf_counter() - start:.1f} s -> {args.out}")
    return 0


def run_evaluate(args) -> int:
    _require_generation(args.data)
    _require_model(args.model)
    from lerobot_lang.ers.estimator import ErsEstimator, UntrustedModelError
    from lerobot_lang.ers.report import evaluate_folder, write_report

    if args.zero_below < 0:
        raise InputError(f"--zero-below must be >= 0, got {args.zero_below}")
    from lerobot_lang.ers.dataset import load_generation_config

    try:
        estimator = ErsEstimator.load(args.model)
    except (UntrustedModelError, ValueError) as error:
        raise InputError(error) from error
    estimator.zero_below_steps = args.zero_below
    config, _ = load_generation_config(args.data)
    if args.retime_brute_force < 0:
        raise InputError(f"--retime-brute-force must be >= 0, got {args.retime_brute_force}")
    empty_table = _cached_table(config, args.cache) if args.retime_brute_force else None
    report = evaluate_folder(args.data, estimator, _empty_ers(config, args.cache, estimator.feature_names),
                             empty_table, args.retime_brute_force)
    write_report(args.out, report)
    print(report["markdown"])
    print(f"-> {args.out}/report.json, {args.out}/table.md")
    return 0


def run_plot(args) -> int:
    _require_generation(args.data)
    if args.model is not None:
        _require_model(args.model)
    from lerobot_lang.ers.dataset import load_generation_config, load_labels
    from lerobot_lang.ers.plots import write_plots

    labels = {lab.index: lab for lab in load_labels(args.data)}
    wanted = args.scenes if args.scenes else sorted(labels)[:4]
    missing = [i for i in wanted if i not in labels]
    if missing:
        raise InputError(f"--scenes {missing} not labelled in {args.data}/scenes")
    estimator = None
    if args.model is not None:
        from lerobot_lang.ers.estimator import ErsEstimator, UntrustedModelError

        try:
            estimator = ErsEstimator.load(args.model)
        except (UntrustedModelError, ValueError) as error:
            raise InputError(error) from error
    config, _ = load_generation_config(args.data)
    if estimator is not None:
        _empty_ers(config, args.cache, estimator.feature_names)  # fails early if ERS_empty is not cached
    written = write_plots(args.out, [labels[i] for i in wanted], config, estimator, args.cache, rrd=args.rrd)
    for path in written:
        print(path)
    return 0
