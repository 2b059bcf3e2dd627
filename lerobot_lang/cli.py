"""The ``lerobot-lang`` command.

Each command is a function that adds its subparser and sets ``run`` (``args -> exit code``); add
new ones to ``COMMANDS`` (top level: ``demo``, ``viz``, later ``augment``, ``check``, ``ers`` ...)
or ``BUILD_SOURCES`` (``build <source>``: ``languagepolicies`` ...). Heavy imports (torch, lerobot,
mujoco; ``lerobot_lang.envs`` imports lerobot) happen inside ``run``, so ``--help`` and bad
arguments answer at once. Bad input is reported as one line on stderr with exit code 2, before
anything is written. ``MUJOCO_GL=egl`` (headless) is defaulted by ``lerobot_lang/__init__``, which
runs before this module.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
from collections.abc import Callable
from pathlib import Path

USAGE_ERROR = 2
SIM_TASKS = ("pick", "pour", "pick_pour", "push")  # lerobot_lang.envs.TASKS, without importing lerobot


class UsageError(Exception):
    """Bad command-line input, reported as one line with exit code 2."""


class OneLineErrorParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are a single stderr line (exit code 2), without the usage block."""

    def error(self, message: str):
        self.exit(USAGE_ERROR, f"{self.prog}: error: {message} (see --help)\n")


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``lerobot-lang`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    from lerobot_lang import video_backend
    from lerobot_lang.check import DatasetCheckFailed

    video_backend.install()

    try:
        return args.run(args)
    except UsageError as error:
        print(f"{parser.prog}: error: {error}", file=sys.stderr)
        return USAGE_ERROR
    except DatasetCheckFailed as error:
        print(f"{parser.prog}: error: {error}", file=sys.stderr)
        return 1


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineErrorParser(
        prog="lerobot-lang",
        description="Language-conditioned imitation learning for LeRobot: datasets, augmentation, checks, benchmarks, rerun, ERS.",
        epilog="Run 'lerobot-lang COMMAND --help' for a command's options.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add_command in COMMANDS:
        add_command(commands)
    for module in COMMAND_MODULES:
        add_module_parser(module, commands)
    return parser


def add_module_parser(module_name: str, subparsers: argparse._SubParsersAction) -> None:
    """Let ``module_name.add_parser(subparsers)`` add its command (it must keep its heavy imports lazy)."""
    import importlib

    importlib.import_module(module_name).add_parser(subparsers)


# ---------------------------------------------------------------- build


def add_build(commands: argparse._SubParsersAction) -> None:
    build = commands.add_parser(
        "build",
        help="build a LeRobot dataset from a source of demonstrations",
        description="Build one LeRobot v3.0 dataset (with lerobot's language columns) from a source.",
    )
    sources = build.add_subparsers(dest="source", required=True, metavar="SOURCE")
    for add_source in BUILD_SOURCES:
        add_source(sources)
    for module in BUILD_SOURCE_MODULES:
        add_module_parser(module, sources)


BUILD_SIM_EXAMPLES = """\
protocols (repeat --protocol for several):
  clutter[=N]                 N real 3D distractors, 0..8 (bare: 2)
  disturbance[=move|push|knock]
                              the target is moved mid-episode; or (TFA) the cup is pushed away as the
                              gripper closes (push), or taken from the gripper once lifted (knock) (bare: move)
  illumination                random light colour and direction
  vocabulary=train|heldout    train words or LanguagePolicies' held-out test words
  interjection                the command changes to another target mid-episode
  visual_distractor           a textured box crosses the camera view once, touching nothing

examples:
  lerobot-lang build sim --task pick --episodes 200 --seed 0 --out data/tabletop_pick
  lerobot-lang build sim --task pour --episodes 100 --seed 1 --out data/pour_clutter \\
      --workers 2 --protocol clutter=3 --protocol illumination
  lerobot-lang build sim --task push --episodes 20 --seed 0 --out data/push --camera-size 96x128 --overwrite

The dataset loads with LeRobotDataset(repo_id, root=OUT, video_backend="pyav") and trains with
lerobot-train --dataset.repo_id=REPO_ID --dataset.root=OUT --dataset.video_backend=pyav.
"""


def add_build_sim(sources: argparse._SubParsersAction) -> None:
    parser = sources.add_parser(
        "sim",
        help="scripted-expert demos in the MuJoCo tabletop",
        description="Record successful scripted-expert demos of one tabletop task as a LeRobot dataset. "
        "Failed expert rollouts are re-drawn; the expert success rate is printed at the end.",
        epilog=BUILD_SIM_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--task", required=True, choices=SIM_TASKS, help="the task to demonstrate")
    parser.add_argument("--episodes", required=True, type=int, metavar="N", help="number of successful demos to keep")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="build seed: same seed, same demos (default 0)")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR", help="dataset directory to create")
    parser.add_argument(
        "--workers", type=int, default=1, metavar="K", help="worker processes, one shard of episodes each (default 1)"
    )
    parser.add_argument(
        "--camera-size", type=parse_camera_size, default=(128, 128), metavar="HxW", help="image size (default 128x128)"
    )
    parser.add_argument(
        "--protocol", action="append", default=[], metavar="NAME[=VALUE]", help="perturbation protocol (see below)"
    )
    parser.add_argument(
        "--overwrite", action="store_true", help="replace an existing dataset at --out once the new one is complete"
    )
    parser.add_argument("--repo-id", metavar="ID", help="dataset repo id (default local/<name of --out>)")
    parser.set_defaults(run=run_build_sim)


def parse_camera_size(text: str) -> tuple[int, int]:
    """Parse ``HxW`` (e.g. ``128x96``) into ``(height, width)``."""
    height, sep, width = text.lower().partition("x")
    if not (sep and height.strip().isdigit() and width.strip().isdigit()):
        raise argparse.ArgumentTypeError(f"expected HxW such as 128x128, got {text!r}")
    return int(height), int(width)


def run_build_sim(args: argparse.Namespace) -> int:
    from dataset_builders.sim import BuildInputError, ExpertGaveUp, build_sim
    from lerobot_lang.envs.protocols import parse_protocols

    try:
        protocol = parse_protocols(args.protocol)
    except ValueError as error:
        raise UsageError(error) from error
    try:
        report = build_sim(
            task=args.task,
            episodes=args.episodes,
            seed=args.seed,
            out=args.out,
            workers=args.workers,
            camera_size=args.camera_size,
            protocol=protocol,
            overwrite=args.overwrite,
            repo_id=args.repo_id,
        )
    except (BuildInputError, FileExistsError) as error:
        raise UsageError(error) from error
    except ExpertGaveUp as error:
        print(f"lerobot-lang: error: {error}", file=sys.stderr)
        return 1
    print(report.summary())
    return 0


# ---------------------------------------------------------------- viz


VIZ_EXAMPLES = """\
examples:
  lerobot-lang viz --root data/pick_pour --episode 3     # -> data/local_pick_pour_episode_3.rrd
  lerobot-lang viz --root data/pick_pour --out outputs/rrd --compress-images
  lerobot-lang viz --root data/pick_pour --episode 3 --policy CKPT --out outputs/ep3_lp.rrd
  rerun data/local_pick_pour_episode_3.rrd               # open it in the rerun viewer

The .rrd has what lerobot-dataset-viz logs (the cameras, state, action on the frame_index and
timestamp timelines) plus the detection boxes (observation.images.top/detections), the sentence,
subtask rows and interjections (language/*), the paraphrases and the task spec.
"""


def add_viz(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "viz",
        help="write one episode of a dataset as a rerun .rrd file",
        description="Write one episode of a LeRobot dataset as a rerun .rrd (lerobot-dataset-viz's view plus\n"
        "detections and language) and print the file's path.",
        epilog=VIZ_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--root", required=True, type=Path, metavar="DS", help="the dataset directory")
    parser.add_argument("--episode", type=int, default=0, metavar="I", help="episode index (default 0)")
    parser.add_argument(
        "--out", type=Path, metavar="DIR|F.rrd",
        help="the .rrd file to write (a name ending in .rrd), or a folder for it (default: the folder that holds DS)"
    )
    parser.add_argument(
        "--repo-id", metavar="ID", help="dataset repo id (default: the build's, else local/<name of DS>)"
    )
    parser.add_argument("--compress-images", action="store_true", help="log JPEG frames: smaller file, lossy images")
    parser.add_argument("--policy", type=Path, metavar="CKPT",
                        help="a pretrained_model folder: replay it on the episode and log its predicted joints,\n"
                        "attention over the detection boxes and phase beside the recording")
    parser.set_defaults(run=run_viz)


def run_viz(args: argparse.Namespace) -> int:
    from lerobot_lang.viz.rerun_episode import VizInputError, check_episode, record_episode

    try:
        check_episode(args.root, args.episode)
    except VizInputError as error:
        raise UsageError(error) from error
    extra = {}
    if args.policy is not None:
        if not (args.policy / "config.json").is_file():
            raise UsageError(f"{args.policy} is not a pretrained_model folder (no config.json)")
        from lerobot_lang.viz.policy_replay import replay_policy
        from lerobot_lang.viz.rerun_episode import default_repo_id

        replay = replay_policy(args.policy, args.root, args.episode, args.repo_id or default_repo_id(args.root))
        extra = {"predicted_actions": replay.actions, "attention": replay.attention, "phase": replay.phase}
    to_file = args.out is not None and args.out.suffix == ".rrd"
    out_dir = args.out.parent / f".{args.out.name}.partial-{os.getpid()}" if to_file else args.out
    try:
        rrd = record_episode(args.root, args.episode, out_dir=out_dir, repo_id=args.repo_id,
                             compress_images=args.compress_images, **extra)
        if to_file:
            os.replace(rrd, args.out)
            rrd = args.out
    finally:
        if to_file:
            shutil.rmtree(out_dir, ignore_errors=True)
    print(rrd.resolve())
    return 0


# ---------------------------------------------------------------- demo


DEMO_EXAMPLES = """\
examples:
  lerobot-lang demo                                   # what `make demo` runs (--out outputs/demo)
  lerobot-lang demo --out /tmp/demo --task push --episodes 3 --seed 1

It writes DIR/dataset (re-running replaces it) and DIR/local_demo_<task>_episode_0.rrd, then (for
pick, pour, pick_pour) trains LanguagePolicies briefly with lerobot-train (DIR/train), evaluates it
with lerobot-eval in lang_tabletop (DIR/eval) and adds its attention and predictions to the .rrd.
A few hundred CPU steps only show the loop closing: do not expect successes from them.
"""


def add_demo(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "demo",
        help="build a small sim dataset, train + evaluate LanguagePolicies briefly, write a rerun .rrd",
        description="Build a small scripted-expert dataset (lerobot-lang build sim) into DIR/dataset, write a\n"
        "rerun .rrd of episode 0 into DIR (lerobot-lang viz), and print where they are and how to open them.",
        epilog=DEMO_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--out", type=Path, default=Path("outputs/demo"), metavar="DIR",
                        help="output folder (default outputs/demo)")
    parser.add_argument("--task", choices=SIM_TASKS, default="pick_pour", help="the task (default pick_pour)")
    parser.add_argument("--episodes", type=int, default=6, metavar="N", help="number of demos (default 6)")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="build seed (default 0)")
    parser.add_argument("--train-steps", type=int, default=300, metavar="N",
                        help="LanguagePolicies training steps (default 300, about 1-2 min on CPU; 0 skips training)")
    parser.add_argument("--eval-episodes", type=int, default=2, metavar="N", help="lerobot-eval episodes (default 2)")
    parser.set_defaults(run=run_demo)


def run_demo(args: argparse.Namespace) -> int:
    for name, low in (("episodes", 1), ("seed", 0), ("train_steps", 0), ("eval_episodes", 1)):
        if getattr(args, name) < low:
            raise UsageError(f"--{name.replace('_', '-')} must be >= {low}, got {getattr(args, name)}")
    out = args.out.expanduser().resolve()
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out} exists and is not a directory")
    repo_id = f"local/demo_{args.task}"
    from dataset_builders.sim import BuildInputError, ExpertGaveUp, build_sim

    try:
        report = build_sim(task=args.task, episodes=args.episodes, seed=args.seed, out=out / "dataset",
                           overwrite=True, repo_id=repo_id)
    except (BuildInputError, FileExistsError) as error:
        raise UsageError(error) from error
    except ExpertGaveUp as error:
        print(f"lerobot-lang: error: {error}", file=sys.stderr)
        return 1
    from lerobot_lang.viz.rerun_episode import record_episode

    policy_lines, extra = "", {}
    if args.train_steps > 0 and args.task != "push":
        checkpoint, success = train_and_eval_lp(report.out, repo_id, args.task, out, args.train_steps, args.eval_episodes)
        from lerobot_lang.viz.policy_replay import replay_policy

        replay = replay_policy(checkpoint, report.out, 0, repo_id)
        extra = {"predicted_actions": replay.actions, "attention": replay.attention, "phase": replay.phase}
        policy_lines = f"""
  policy    {checkpoint}
            LanguagePolicies, {args.train_steps} lerobot-train steps on CPU (a smoke run, not a trained policy)
  eval      {out / 'eval' / 'eval_info.json'}
            lerobot-eval in lang_tabletop: pc_success {success:.0f}% over {args.eval_episodes} episodes"""
    rrd = record_episode(report.out, 0, out_dir=out, repo_id=repo_id, **extra).resolve()
    print(f"""
demo finished:
  dataset   {report.out}
            {report.episodes} {report.task!r} episodes, {report.frames} frames, built in {report.seconds:.0f}s
            expert success rate {report.success_rate:.0%} ({report.episodes}/{report.attempts} rollouts)
  rerun     {rrd}
            episode 0: camera with detection boxes, language, state and action{" and the policy's attention, predictions and phase" if extra else ""}{policy_lines}

open them:
  rerun {rrd}
  python -c 'from lerobot.datasets.lerobot_dataset import LeRobotDataset; \
print(LeRobotDataset("{repo_id}", root="{report.out}", video_backend="pyav"))'
  lerobot-lang viz --root {report.out} --episode 1     # another episode as .rrd""")
    return 0


def train_and_eval_lp(dataset: Path, repo_id: str, task: str, out: Path, steps: int, episodes: int) -> tuple[Path, float]:
    """Unmodified lerobot-train (LanguagePolicies) then lerobot-eval (lang_tabletop), as subprocesses."""
    import json
    import shutil
    import subprocess

    bin_dir = Path(sys.executable).parent
    for folder in ("train", "eval"):
        shutil.rmtree(out / folder, ignore_errors=True)
    train = [f"--dataset.repo_id={repo_id}", f"--dataset.root={dataset}", "--dataset.video_backend=pyav",
             "--policy.type=languagepolicies", "--policy.device=cpu", "--policy.push_to_hub=false",
             "--policy.max_length=224", "--policy.max_tokens=24", "--policy.optimizer_lr=0.001",
             f"--steps={steps}", "--batch_size=16", "--num_workers=0", f"--save_freq={steps}", "--log_freq=50",
             f"--output_dir={out / 'train'}"]
    checkpoint = out / "train" / "checkpoints" / "last" / "pretrained_model"
    evaluate = [f"--policy.path={checkpoint}", "--policy.device=cpu", "--env.type=lang_tabletop", f"--env.task={task}",
                f"--eval.n_episodes={episodes}", "--eval.batch_size=1", f"--output_dir={out / 'eval'}"]
    for script, argv in (("lerobot-train", train), ("lerobot-eval", evaluate)):
        print(f"[demo] {script} ...", flush=True)
        result = subprocess.run([str(bin_dir / script), *argv], capture_output=True, text=True)
        (out / f"{script}.log").write_text(result.stdout + result.stderr)
        if result.returncode != 0:
            raise RuntimeError(f"{script} failed (log: {out / f'{script}.log'}):\n{result.stderr[-2000:]}")
    return checkpoint, json.loads((out / "eval" / "eval_info.json").read_text())["overall"]["pc_success"]


# ---------------------------------------------------------------- bench


BENCH_PROTOCOLS = ("benign", "heldout", "illumination", "disturbance", "interjection", "clutter", "push")  # = bench.PROTOCOLS
BENCH_EXAMPLES = """\
examples:
  lerobot-lang bench lp --policy outputs/train/lp/checkpoints/last/pretrained_model --out outputs/bench/lp
  lerobot-lang bench lp --policy CKPT --out DIR --protocols benign,heldout --episodes 20 --policy-arg=--policy.mc_samples=50
  lerobot-lang bench lp --policy CKPT --out DIR --protocols interjection --episodes 4 --rrd 1   # + .rrd per rollout
  lerobot-lang bench lp --policy CKPT --out DIR --task pick --protocols benign,clutter,push --episodes 50 \
      --policy-arg=--env.observation_height=64 --policy-arg=--env.observation_width=64   # a 64x64-camera policy

For each protocol it runs lerobot-eval (with --env.record_dir) and writes DIR/results.{md,json,png}
with LP's metrics beside the LP paper's numbers.
"""


def add_bench(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "bench", help="score a policy under the lang_tabletop protocols with LP's metrics",
        description="Run lerobot-eval over lang_tabletop protocols and tabulate LanguagePolicies' metrics\n"
        "(Pick, Pour, Seq, Dtc, PIn, QDif, MAE, Dst, per-feature pour success) beside the paper's, with the\n"
        "success rate, nDTW / SDTW of the TCP path against the scripted expert's on the same scene (d_th 0.1 m)\n"
        "the share of episodes a disturbance actually hit, and the success rate among those (recovered).",
        epilog=BENCH_EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("suite", choices=["lp"], help="the metric suite (lp: LanguagePolicies')")
    parser.add_argument("--policy", required=True, type=Path, metavar="CKPT", help="a pretrained_model folder")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR", help="where results and eval runs go")
    parser.add_argument("--protocols", default="benign,heldout,illumination,disturbance,interjection",
                        help=f"comma-separated, from {','.join(BENCH_PROTOCOLS)}")
    parser.add_argument("--task", default="pick_pour", choices=["pick", "pour", "pick_pour"])
    parser.add_argument("--episodes", type=int, default=100, help="test scenes per protocol (default 100)")
    parser.add_argument("--batch-size", type=int, default=2, help="parallel envs in lerobot-eval (default 2)")
    parser.add_argument("--subtask-commands", action="store_true",
                        help="pick_pour: give LP's two commands in turn (pick, then pour) instead of one sentence")
    parser.add_argument("--policy-arg", action="append", default=[], metavar="ARG",
                        help="extra lerobot-eval argument, e.g. --policy-arg=--policy.mc_samples=50 (repeatable)")
    parser.add_argument("--rrd", type=int, default=0, metavar="N",
                        help="also write rerun recordings (camera, detections, language, actions, and the policy's "
                        "attention, phase and predictions) of the first N rollouts of each eval env to "
                        "DIR/<protocol>/rrd/ (default 0: none)")
    parser.set_defaults(run=run_bench)


def run_bench(args: argparse.Namespace) -> int:
    protocols = [p.strip() for p in args.protocols.split(",") if p.strip()]
    unknown = sorted(set(protocols) - set(BENCH_PROTOCOLS))
    if unknown or not protocols:
        raise UsageError(f"unknown protocol(s) {unknown or protocols}; choose from {', '.join(BENCH_PROTOCOLS)}")
    if args.episodes < 1 or args.batch_size < 1 or args.rrd < 0:
        raise UsageError("--episodes and --batch-size must be at least 1, --rrd at least 0")
    if not (args.policy / "config.json").is_file():
        raise UsageError(f"{args.policy} is not a pretrained_model folder (no config.json)")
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


COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [add_demo, add_build, add_viz, add_bench]
BUILD_SOURCES: list[Callable[[argparse._SubParsersAction], None]] = [add_build_sim]
# Commands defined beside the code they drive; each module has ``add_parser(subparsers)``.
COMMAND_MODULES: tuple[str, ...] = ("lerobot_lang.check", "lerobot_lang.augment.cli", "lerobot_lang.hub", "lerobot_lang.ers.cli")
BUILD_SOURCE_MODULES: tuple[str, ...] = ("dataset_builders.languagepolicies", "dataset_builders.asor")
