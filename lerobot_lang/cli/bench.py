"""``lerobot-lang bench lp``: a policy under the lang_tabletop protocols, scored with LanguagePolicies' metrics."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lerobot_lang.cli.parsing import require_checkpoint
from lerobot_lang.errors import InputError
from lerobot_lang.tasks import BENCH_PROTOCOLS, BENCH_TASKS, DEFAULT_BENCH_PROTOCOLS

EXAMPLES = """\
examples:
  lerobot-lang bench lp --policy outputs/train/lp/checkpoints/last/pretrained_model --out outputs/bench/lp
  lerobot-lang bench lp --policy CKPT --out DIR --protocols benign,heldout --episodes 20 --policy-arg=--policy.mc_samples=50
  lerobot-lang bench lp --policy CKPT --out DIR --protocols interjection --episodes 4 --rrd 1   # + .rrd per rollout
  lerobot-lang bench lp --policy CKPT --out DIR --task pick --protocols benign,clutter,push --episodes 50 \
      --policy-arg=--env.observation_height=64 --policy-arg=--env.observation_width=64   # a 64x64-camera policy

  lerobot-lang bench table --config configs/eval/asor_table_5_1.yaml          # build, train, score: ASOR Table 5.1
  lerobot-lang bench table --config configs/eval/tfa_push_recovery.yaml --episodes 20 --out outputs/tables/push_quick

For each protocol `lp` runs lerobot-eval (with --env.record_dir) and writes DIR/results.{md,json,png}
with LP's metrics beside the LP paper's numbers. `table` builds the config's datasets, trains each row
(lerobot-train, the same budget per row), scores every row on the same scenes with `lp`'s metrics and
writes DIR/table.{md,json} with 95 % Wilson intervals beside the paper; every step resumes.
"""


def add_parser(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "bench", help="score a policy under the lang_tabletop protocols (lp), or reproduce a seed paper's table (table)",
        description="Run lerobot-eval over lang_tabletop protocols and tabulate LanguagePolicies' metrics\n"
        "(Pick, Pour, Seq, Dtc, PIn, QDif, MAE, Dst, per-feature pour success) beside the paper's, with the\n"
        "success rate, nDTW / SDTW of the TCP path against the scripted expert's on the same scene (d_th 0.1 m)\n"
        "the share of episodes a disturbance actually hit, and the success rate among those (recovered).",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("suite", choices=["lp", "table"],
                        help="lp: one policy under LanguagePolicies' metrics; table: a seed paper's comparison "
                        "from --config")
    parser.add_argument("--policy", type=Path, metavar="CKPT", help="lp: a pretrained_model folder")
    parser.add_argument("--config", type=Path, metavar="YAML",
                        help="table: a table config, e.g. configs/eval/asor_table_5_1.yaml")
    parser.add_argument("--rows", default=None, metavar="NAMES",
                        help="table: train and score only these comma-separated rows (e.g. one per core or "
                        "machine); a later run without --rows reuses them and writes the table")
    parser.add_argument("--scored-only", action="store_true",
                        help="table: build, train and score nothing; write DIR/table.{md,json} from the rows "
                        "already scored there (the others named as not run), e.g. a look at a table in progress")
    parser.add_argument("--datasets-only", action="store_true",
                        help="table: build the config's datasets (under DIR/../data) and stop, e.g. while other "
                        "cores train rows, so that a later run only trains and scores")
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help="where results and eval runs go (lp: required; table: default outputs/tables/<name>)")
    parser.add_argument("--protocols", default=",".join(DEFAULT_BENCH_PROTOCOLS),
                        help=f"comma-separated, from {','.join(BENCH_PROTOCOLS)} (default {','.join(DEFAULT_BENCH_PROTOCOLS)})")
    parser.add_argument("--task", default="pick_pour", choices=BENCH_TASKS, help="the task (default pick_pour)")
    parser.add_argument("--episodes", type=int, default=None,
                        help="test scenes per protocol (default 100; table: the config's)")
    parser.add_argument("--batch-size", type=int, default=1,
                        help="envs per lerobot-eval batch (default 1: on 2 cores a batch of 2 was no faster, 0.97 "
                        "episodes/s either way, and async envs slower, 0.81; benchmarks/RESULTS.md, issue 17)")
    parser.add_argument("--subtask-commands", action="store_true",
                        help="pick_pour: give LP's two commands in turn (pick, then pour) instead of one sentence")
    parser.add_argument("--policy-arg", action="append", default=[], metavar="ARG",
                        help="extra lerobot-eval argument, e.g. --policy-arg=--policy.mc_samples=50 (repeatable)")
    parser.add_argument("--rrd", type=int, default=0, metavar="N",
                        help="also write rerun recordings (camera, detections, language, actions, and the policy's "
                        "attention, phase and predictions) of the first N rollouts of each eval env to "
                        "DIR/<protocol>/rrd/ (default 0: none)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    if args.suite == "table":
        return run_table(args)
    if args.policy is None or args.out is None:
        raise InputError("bench lp needs --policy CKPT and --out DIR")
    args.episodes = 100 if args.episodes is None else args.episodes
    protocols = [p.strip() for p in args.protocols.split(",") if p.strip()]
    unknown = sorted(set(protocols) - set(BENCH_PROTOCOLS))
    if unknown or not protocols:
        raise InputError(f"unknown protocol(s) {unknown or protocols}; choose from {', '.join(BENCH_PROTOCOLS)}")
    if args.episodes < 1 or args.batch_size < 1 or args.rrd < 0:
        raise InputError("--episodes and --batch-size must be at least 1, --rrd at least 0")
    require_checkpoint(args.policy)
    from lerobot_lang.bench import bench_lp

    args.out.mkdir(parents=True, exist_ok=True)
    tables = bench_lp(args.policy, args.out, protocols, args.task, args.episodes, args.batch_size, args.policy_arg,
                      command="lerobot-lang " + " ".join(sys.argv[1:]), subtask_commands=args.subtask_commands,
                      rrd=args.rrd)
    for name, table in tables.items():
        print(f"{name:>12}: success {table['success']:.2f}  Pick {table['Pick']:.2f}  Pour {table['Pour']:.2f}  "
              f"Seq {table['Seq']:.2f}  ({table['episodes']} episodes)")
    for rrd in sorted(args.out.glob("*/rrd/*.rrd")) if args.rrd else []:
        print(f"recording: {rrd.resolve()}")
    print(f"tables: {(args.out / 'results.md').resolve()}  chart: {(args.out / 'results.png').resolve()}")
    return 0


def run_table(args: argparse.Namespace) -> int:
    if args.config is None:
        raise InputError("bench table needs --config YAML (one of configs/eval/*.yaml)")
    if args.episodes is not None and args.episodes < 1:
        raise InputError("--episodes must be at least 1")
    from lerobot_lang.bench_tables import load_table
    from lerobot_lang.bench_tables import run_table as run_spec

    spec = load_table(args.config)
    out = args.out or Path("outputs") / "tables" / spec.name
    rows = [r.strip() for r in args.rows.split(",") if r.strip()] if args.rows else None
    if args.scored_only and (rows or args.datasets_only):
        raise InputError("--scored-only tabulates what is there: it takes neither --rows nor --datasets-only")
    if args.datasets_only:
        from lerobot_lang.bench_tables import ensure_datasets

        for name, path in ensure_datasets(spec, out.parent / "data").items():
            print(f"{name}: {path.resolve()}")
        return 0
    if run_spec(spec, out, args.episodes, rows=rows, scored_only=args.scored_only) is None:
        print(f"rows {', '.join(rows)} trained and scored under {out.resolve()}; run without --rows for the table")
        return 0
    print((out / "table.md").read_text())
    print(f"table: {(out / 'table.md').resolve()}  data: {(out / 'table.json').resolve()}")
    return 0
