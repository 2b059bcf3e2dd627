"""``lerobot-lang demo`` (what ``make demo`` runs): build, train, evaluate and record, briefly."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lerobot_lang.cli.parsing import require_at_least
from lerobot_lang.errors import InputError, SubprocessFailed, last_error_line
from lerobot_lang.tasks import TASKS

EXAMPLES = """\
examples:
  lerobot-lang demo                                   # what `make demo` runs (--out outputs/demo)
  lerobot-lang demo --out /tmp/demo --task push --episodes 3 --seed 1

It writes DIR/dataset (re-running replaces it) and DIR/local_demo_<task>_episode_0.rrd, then (for
pick, pour, pick_pour) trains LanguagePolicies briefly with lerobot-train (DIR/train), evaluates it
with lerobot-eval in lang_tabletop (DIR/eval) and adds its attention and predictions to the .rrd.
A few hundred CPU steps only show the loop closing: do not expect successes from them.

Then it evaluates the LanguagePolicies checkpoint shipped with the package (trained for an hour on
2 CPU cores; lerobot_lang/checkpoints/lp_pick_pour, see its provenance.json) with lerobot-eval on
unseen pick_pour scenes, given as LP's two commands (DIR/shipped_eval), prints its success rate and
writes the .rrd of one of its successful rollouts (--shipped-episodes 0 skips this).
"""


def add_parser(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "demo",
        help="build a small sim dataset, train + evaluate LanguagePolicies briefly, write a rerun .rrd",
        description="Build a small scripted-expert dataset (lerobot-lang build sim) into DIR/dataset, write a\n"
        "rerun .rrd of episode 0 into DIR (lerobot-lang viz), and print where they are and how to open them.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--out", type=Path, default=Path("outputs/demo"), metavar="DIR",
                        help="output folder (default outputs/demo)")
    parser.add_argument("--task", choices=TASKS, default="pick_pour", help="the task (default pick_pour)")
    parser.add_argument("--episodes", type=int, default=6, metavar="N", help="number of demos (default 6)")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="build seed (default 0)")
    parser.add_argument("--train-steps", type=int, default=300, metavar="N",
                        help="LanguagePolicies training steps (default 300, about 1-2 min on CPU; 0 skips training)")
    parser.add_argument("--eval-episodes", type=int, default=2, metavar="N", help="lerobot-eval episodes (default 2)")
    parser.add_argument("--shipped-episodes", type=int, default=10, metavar="N",
                        help="unseen pick_pour scenes to evaluate the shipped checkpoint on (default 10; 0 skips)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    require_at_least(args, episodes=1, seed=0, train_steps=0, eval_episodes=1, shipped_episodes=0)
    out = args.out.expanduser().resolve()
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} exists and is not a directory")
    repo_id = f"local/demo_{args.task}"
    from dataset_builders.sim import build_sim
    from lerobot_lang.viz.rerun_episode import record_episode

    report = build_sim(task=args.task, episodes=args.episodes, seed=args.seed, out=out / "dataset",
                       overwrite=True, repo_id=repo_id)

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
    shipped_lines = shipped_checkpoint_lines(out, args.shipped_episodes) if args.shipped_episodes else ""
    print(f"""
demo finished:
  dataset   {report.out}
            {report.episodes} {report.task!r} episodes, {report.frames} frames, built in {report.seconds:.0f}s
            expert success rate {report.success_rate:.0%} ({report.episodes}/{report.attempts} rollouts)
  rerun     {rrd}
            episode 0: camera with detection boxes, language, state and action{" and the policy's attention, predictions and phase" if extra else ""}{policy_lines}{shipped_lines}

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

    for folder in ("train", "eval"):
        shutil.rmtree(out / folder, ignore_errors=True)
    checkpoint = out / "train" / "checkpoints" / "last" / "pretrained_model"
    for script, argv in (("lerobot-train", train_arguments(dataset, repo_id, out, steps)),
                         ("lerobot-eval", eval_arguments(checkpoint, task, out, episodes))):
        print(f"[demo] {script} ...", flush=True)
        result = subprocess.run([str(Path(sys.executable).parent / script), *argv], capture_output=True, text=True, check=False)
        log = out / f"{script}.log"
        log.write_text(result.stdout + result.stderr)
        if result.returncode != 0:
            raise SubprocessFailed(script, result.returncode, log, last_error_line(result.stderr))
    return checkpoint, json.loads((out / "eval" / "eval_info.json").read_text())["overall"]["pc_success"]


def train_arguments(dataset: Path, repo_id: str, out: Path, steps: int) -> list[str]:
    """The demo's lerobot-train flags: LanguagePolicies, briefly, on the CPU."""
    return [f"--dataset.repo_id={repo_id}", f"--dataset.root={dataset}", "--dataset.video_backend=pyav",
            "--policy.type=languagepolicies", "--policy.device=cpu", "--policy.push_to_hub=false",
            "--policy.max_length=224", "--policy.max_tokens=24", "--policy.optimizer_lr=0.001",
            f"--steps={steps}", "--batch_size=16", "--num_workers=0", f"--save_freq={steps}", "--log_freq=50",
            f"--output_dir={out / 'train'}"]


def eval_arguments(checkpoint: Path, task: str, out: Path, episodes: int) -> list[str]:
    """The demo's lerobot-eval flags: the trained checkpoint in lang_tabletop."""
    return [f"--policy.path={checkpoint}", "--policy.device=cpu", "--env.type=lang_tabletop", f"--env.task={task}",
            f"--eval.n_episodes={episodes}", "--eval.batch_size=1", f"--output_dir={out / 'eval'}"]


def shipped_checkpoint_lines(out: Path, episodes: int) -> str:
    """Evaluate the shipped LP checkpoint (lerobot-eval, LP's two commands) and write one success's .rrd."""
    from lerobot_lang.checkpoints import SHIPPED_LP, shipped_metrics
    from lerobot_lang.viz.rollout_rrd import rollout_to_rrd

    success, rollouts = eval_shipped(SHIPPED_LP, out / "shipped_eval", episodes)
    chosen = next(((path, "succeeded") for path, outcome in rollouts if outcome == "success"),
                  next(((path, "picked the cup; the pour missed") for path, outcome in rollouts if outcome == "pick"),
                       None))
    rrd = rollout_to_rrd(chosen[0], out / f"shipped_lp_{chosen[0].stem}.rrd", SHIPPED_LP).resolve() if chosen else None
    recorded = shipped_metrics()
    return f"""
  shipped   {SHIPPED_LP}
            LanguagePolicies trained for {recorded['training']} ({recorded['data']}); its recorded bench:
            {recorded['summary']}
  eval      {out / 'shipped_eval' / 'eval' / 'eval_info.json'}
            lerobot-eval, {episodes} unseen pick_pour scenes (pick, then pour): pc_success {success:.0f}%
  rerun     {f"{rrd}" if rrd else 'no rollout picked its cup among these scenes: no .rrd written'}
            {f"a rollout that {chosen[1]}" if rrd else ""}"""


def eval_shipped(checkpoint: Path, out: Path, episodes: int) -> tuple[float, list[tuple[Path, str]]]:
    """lerobot-eval of ``checkpoint`` on ``episodes`` pick_pour scenes, each rollout saved: (pc_success,
    [(rollout .npz, "success" | "pick" | "fail")])."""
    import json
    import shutil
    import subprocess

    import numpy as np

    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    argv = [*eval_arguments(checkpoint, "pick_pour", out, episodes), "--env.subtask_commands=true",
            "--policy.restart_on_new_command=true", f"--env.record_dir={out / 'records'}",
            f"--env.record_rollouts={episodes}", f"--seed={SHIPPED_EVAL_SEED}"]
    print(f"[demo] lerobot-eval of the shipped checkpoint on {episodes} scenes ...", flush=True)
    result = subprocess.run([str(Path(sys.executable).parent / "lerobot-eval"), *argv], capture_output=True, text=True, check=False)
    log = out / "lerobot-eval.log"
    log.write_text(result.stdout + result.stderr)
    if result.returncode != 0:
        raise SubprocessFailed("lerobot-eval", result.returncode, log, last_error_line(result.stderr))
    from lerobot_lang.envs.recording import read_episodes

    picked = {ep["seed"] for ep in read_episodes(out / "records") if any(i["pick_done"] for i in ep["infos"])}
    rollouts = []
    for path in sorted((out / "records" / "rollouts").glob("rollout-*.npz")):
        seed = int(path.stem.removeprefix("rollout-"))
        rollouts.append((path, "success" if np.load(path)["success"].any() else "pick" if seed in picked else "fail"))
    return json.loads((out / "eval" / "eval_info.json").read_text())["overall"]["pc_success"], rollouts


SHIPPED_EVAL_SEED = 200_000  # unseen scenes: apart from the builders' hashed seeds and the bench's 100,000
