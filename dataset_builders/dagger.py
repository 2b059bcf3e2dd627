"""DAgger with the scripted expert (Ross et al. 2011; issue 15, item 5): ``lerobot-lang dagger``.

Each round ``r`` (1, 2, ...) of a run:

1. **Roll out** the current policy on ``episodes`` fresh scenes of the source dataset's task, camera
   and protocols. At each step the scripted expert acts with probability ``beta_r = beta * beta_decay^(r-1)``,
   the policy otherwise (:func:`lerobot_lang.envs.rollout.collect_episode` with a learner). Every
   visited state is labelled with the expert's action, replanned from the measured joints, and the
   ``actor`` column (:data:`lerobot_lang.envs.episode.ACTOR_FEATURE`) says who acted.
2. **Write** the rollouts as a dataset with the source's features (``WORK/round_r/rollouts``), then
   **aggregate** it with the previous round's data by lerobot's ``aggregate_datasets``, sidecar
   rebuilt by uid (:func:`lerobot_lang.repair.repair_sidecar`): ``WORK/round_r/dataset``, checked.
3. **Train** from the current checkpoint on the aggregate (with ``augment="asor"``, on its ASOR
   synthetic-clutter copy ``WORK/round_r/dataset_asor``, made by ``augment asor-clutter --sprites sim``
   as the ASOR types' training data is): an unmodified ``lerobot-train --resume=true`` from the
   checkpoint's training state for ``steps`` more steps (weights, optimizer and step count carry over,
   and so does the checkpoint's processor: lerobot keeps a resumed run's normalisation stats). Not
   ``--policy.path``: lerobot's fine-tuning overwrites the saved normaliser with the new dataset's raw
   min/max, which undoes our policies' widened and state/action-shared range (``common/processor_minmax``)
   that the residual policies' offsets are taken in (rvlnbert's DAgger arm fell to Dtc 0 that way,
   RESULTS.md). A checkpoint without its ``training_state`` folder is fine-tuned with ``--policy.path``,
   with a warning.
4. **Evaluate** the new checkpoint alone (``lerobot-lang bench``'s benign protocol, its unseen
   scenes) on ``eval_episodes`` episodes.

Round 0 is the starting checkpoint's evaluation. After each complete round, ``WORK/progress.json`` and
``WORK/success.png`` (success against round) are rewritten and the round's aggregate is published as
``OUT`` (atomic, checked): a killed run leaves ``OUT`` at the last complete round, and the same command
resumes after it (a half-done round is redone from its start).
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import subprocess
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from lerobot_lang.errors import Failure, InputError
from lerobot_lang.publish import prepare_output, publish, workspace_for

PROGRESS_FILE = "progress.json"
RUN_KEYS = ("policy", "root", "episodes", "beta", "beta_decay", "steps", "eval_episodes", "seed", "train_args",
            "augment")
AUGMENTS = ("none", "asor")


class DaggerInputError(InputError):
    """The DAgger run cannot start (bad arguments, a source that is not a sim build); nothing written."""


@dataclass
class DaggerConfig:
    """One ``lerobot-lang dagger`` run."""

    policy: Path
    """The starting checkpoint (a ``pretrained_model`` folder, trained on ``root``)."""
    root: Path
    """The source dataset: a ``lerobot-lang build sim`` dataset (the expert needs its scenes)."""
    out: Path
    """The aggregated dataset written after each round (source + every round's rollouts)."""
    rounds: int = 3
    """DAgger rounds."""
    episodes: int = 20
    """Rollouts per round."""
    beta: float = 0.5
    """Probability that the expert acts at a step, in round 1."""
    beta_decay: float = 0.5
    """beta is multiplied by this each round (Ross et al.'s decaying mixture)."""
    steps: int = 2000
    """lerobot-train steps per round."""
    eval_episodes: int = 20
    """Episodes of the policy alone after each round, and of the starting one (0 skips)."""
    seed: int = 0
    """Seed of the rollout scenes, the mixing draws and training."""
    work: Path | None = None
    """Rounds, checkpoints and progress (default: ``OUT`` with ``.dagger`` appended)."""
    train_args: list[str] = field(default_factory=list)
    """Extra ``lerobot-train`` flags for every round (for example ``--batch_size=16``)."""
    augment: str = "none"
    """"asor": train each round on the aggregate's ASOR synthetic-clutter copy (``augment asor-clutter
    --sprites sim``, seed ``seed + round``), for ``asor_ia`` / ``asor_ea``, whose training reads its
    streams; ``root`` stays the plain build the streams were made from. "none": the aggregate itself."""
    overwrite: bool = False
    """Start afresh, replacing ``OUT`` and ``work``, rather than resume."""

    def __post_init__(self):
        self.policy, self.root, self.out = (Path(p).expanduser().resolve() for p in (self.policy, self.root, self.out))
        self.work = Path(self.work).expanduser().resolve() if self.work else self.out.with_name(self.out.name + ".dagger")

    def beta_of(self, round_: int) -> float:
        return self.beta * self.beta_decay ** (round_ - 1)

    def run_record(self) -> dict:
        return {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(self).items() if k in RUN_KEYS}


def check_inputs(cfg: DaggerConfig) -> dict:
    """The source's build record; raises :class:`DaggerInputError` before anything is written."""
    from lerobot_lang.envs.episode import ACTOR_FEATURE
    from lerobot_lang.sidecar import read_build

    for name, value, low in (("rounds", cfg.rounds, 1), ("episodes", cfg.episodes, 1), ("steps", cfg.steps, 1),
                             ("eval_episodes", cfg.eval_episodes, 0), ("seed", cfg.seed, 0)):
        if not isinstance(value, int) or isinstance(value, bool) or value < low:
            raise DaggerInputError(f"{name} must be an integer >= {low}, got {value!r}")
    if cfg.augment not in AUGMENTS:
        raise DaggerInputError(f"augment must be one of {', '.join(AUGMENTS)}, got {cfg.augment!r}")
    for name, value in (("beta", cfg.beta), ("beta_decay", cfg.beta_decay)):
        if not 0.0 <= value <= 1.0:
            raise DaggerInputError(f"{name} must be in 0..1, got {value!r}")
    if not (cfg.policy / "config.json").is_file():
        raise DaggerInputError(f"{cfg.policy}: not a policy checkpoint (no config.json); pass a pretrained_model folder")
    info_file = cfg.root / "meta" / "info.json"
    if not info_file.is_file():
        raise DaggerInputError(f"{cfg.root}: not a LeRobot dataset (no meta/info.json)")
    build = read_build(cfg.root) or {}
    if build.get("builder") not in ("sim", "dagger"):
        raise DaggerInputError(f"{cfg.root}: DAgger needs a `lerobot-lang build sim` dataset (build.json builder "
                               f"'sim'), got {build.get('builder')!r}: the scripted expert labels lang_tabletop scenes")
    if ACTOR_FEATURE not in json.loads(info_file.read_text())["features"]:
        raise DaggerInputError(f"{info_file}: no {ACTOR_FEATURE!r} feature (a build from before DAgger); rebuild it "
                               "with `lerobot-lang build sim` so that the rollouts can be merged with it")
    if cfg.out in (cfg.root, cfg.work) or cfg.root.is_relative_to(cfg.work):
        raise DaggerInputError(f"--out {cfg.out} must differ from --root and from the work folder {cfg.work}")
    return build


def run_dagger(cfg: DaggerConfig, log=print) -> list[dict]:
    """Run (or resume) the rounds; returns the progress rows (round 0 first)."""
    build = check_inputs(cfg)
    rows = _start_or_resume(cfg)
    checkpoint = Path(rows[-1]["checkpoint"]) if rows else cfg.policy
    if not rows:
        rows.append(_round_zero(cfg, build))
        _save_progress(cfg, rows)
    for round_ in range(len(rows), cfg.rounds + 1):
        folder = cfg.work / f"round_{round_}"
        shutil.rmtree(folder, ignore_errors=True)  # a half-done round is redone
        beta = cfg.beta_of(round_)
        records = _rollouts(cfg, build, checkpoint, round_, beta)
        rollouts = _write_rollouts(cfg, build, records, folder / "rollouts", round_, beta)
        previous = cfg.root if round_ == 1 else cfg.work / f"round_{round_ - 1}" / "dataset"
        dataset = aggregate([previous, rollouts], folder / "dataset", repo_id=f"local/dagger_round_{round_}")
        checkpoint = _train(cfg, checkpoint, _training_data(cfg, dataset, round_), folder / "train", log)
        rows.append({"round": round_, "beta": beta, "checkpoint": str(checkpoint), "dataset": str(dataset),
                     "rollout_success": float(np.mean([r.success for r in records])),
                     "policy_step_share": _policy_share(records),
                     "episodes": _episode_count(dataset),
                     "eval_success": _evaluate(cfg, build, checkpoint, folder / "bench")})
        _publish_copy(dataset, cfg.out)
        _save_progress(cfg, rows)
        log(f"round {round_}: beta {beta:.3f}, rollouts {rows[-1]['rollout_success']:.0%} successful "
            f"({rows[-1]['policy_step_share']:.0%} of steps by the policy), policy alone "
            f"{_pct(rows[-1]['eval_success'])}; {cfg.out} has {rows[-1]['episodes']} episodes")
    return rows


def _start_or_resume(cfg: DaggerConfig) -> list[dict]:
    progress = cfg.work / PROGRESS_FILE
    if cfg.overwrite:
        shutil.rmtree(cfg.work, ignore_errors=True)
    elif progress.is_file():
        saved = json.loads(progress.read_text())
        if saved["run"] != cfg.run_record():
            changed = sorted(k for k in RUN_KEYS if saved["run"].get(k) != cfg.run_record().get(k))
            raise DaggerInputError(f"{progress} is a run with other settings ({', '.join(changed)}); "
                                   "pass --overwrite to start afresh, or another --out")
        return saved["rounds"]
    elif cfg.out.exists():
        raise DaggerInputError(f"{cfg.out} exists and {progress} does not: pass --overwrite to replace it")
    cfg.work.mkdir(parents=True, exist_ok=True)
    return []


def _round_zero(cfg: DaggerConfig, build: dict) -> dict:
    return {"round": 0, "beta": None, "checkpoint": str(cfg.policy), "dataset": str(cfg.root),
            "rollout_success": None, "policy_step_share": None,
            "episodes": _episode_count(cfg.root),
            "eval_success": _evaluate(cfg, build, cfg.policy, cfg.work / "round_0" / "bench")}


class PolicyLearner:
    """A checkpoint as a DAgger learner: one recorded frame and the command in, the next action out,
    through the checkpoint's own processors, as lerobot-eval feeds it."""

    def __init__(self, checkpoint: Path):
        from lerobot_lang.viz.policy_replay import load_policy

        self.policy, self.pre, self.post = load_policy(checkpoint)

    def reset(self) -> None:
        self.policy.reset()

    def __call__(self, frame: dict, sentence: str) -> np.ndarray:
        import torch

        from lerobot_lang.viz.policy_replay import as_policy_tensor

        batch = {k: as_policy_tensor(k, v) for k, v in frame.items()}
        batch["task"] = [sentence]
        with torch.inference_mode():
            action = self.post(self.policy.select_action(self.pre(batch)))
        return np.asarray(action[0], dtype=np.float32)


def _rollouts(cfg: DaggerConfig, build: dict, checkpoint: Path, round_: int, beta: float) -> list:
    from tqdm import tqdm

    from dataset_builders.sim import expert_seed
    from lerobot_lang.envs.rollout import collect_episode
    from lerobot_lang.tasks import Protocol

    learner = PolicyLearner(checkpoint)
    protocol = Protocol(**(build.get("protocol") or {}))
    records = []
    for i in tqdm(range(cfg.episodes), desc=f"round {round_} rollouts (beta {beta:.2f})", unit="ep"):
        record = collect_episode(build["task"], expert_seed(cfg.seed, round_ * 1_000_003 + i, 0),
                                 camera_size=tuple(build["camera_size"]), protocol=protocol,
                                 cameras=tuple(build["cameras"]), learner=learner, beta=beta)
        if record.length:
            records.append(record)
    if not records:
        raise Failure(f"round {round_}: no rollout recorded a single frame")
    return records


def _write_rollouts(cfg: DaggerConfig, build: dict, records: list, out: Path, round_: int, beta: float) -> Path:
    from dataset_builders.writer import write_dataset
    from lerobot_lang.tasks import CONTROL_HZ

    command = shlex.join(["lerobot-lang", "dagger", "--policy", str(cfg.policy), "--root", str(cfg.root),
                          "--out", str(cfg.out), "--rounds", str(cfg.rounds), "--episodes", str(cfg.episodes)])
    info = {k: build[k] for k in ("catalog_version", "task", "camera_size", "cameras", "image_storage", "protocol",
                                  "protocols") if k in build}
    return write_dataset(records, out, repo_id=f"local/dagger_rollouts_{round_}", fps=CONTROL_HZ, build_command=command,
                         image_storage=build.get("image_storage", "video"),
                         build_info={**info, "builder": "dagger", "round": round_, "beta": beta, "seed": cfg.seed})


def aggregate(roots: list[Path], out: Path, repo_id: str) -> Path:
    """``roots`` merged into one dataset at ``out`` by lerobot's ``aggregate_datasets``, with the sidecar
    rebuilt from theirs (matched by episode uid), checked and published atomically."""
    from dataset_builders.writer import merge_datasets
    from lerobot_lang.repair import repair_sidecar

    out = prepare_output(out, overwrite=False)
    with workspace_for(out) as workspace:
        merged = workspace / "dataset"
        merge_datasets(roots, merged, repo_id)
        repair_sidecar(merged, list(roots), command=f"lerobot-lang dagger: aggregate of {', '.join(map(str, roots))}")
        publish(merged, out, workspace, overwrite=False)
    return out


def _training_data(cfg: DaggerConfig, dataset: Path, round_: int) -> Path:
    """The round's aggregate, or with ``augment="asor"`` its ASOR streams copy beside it."""
    if cfg.augment == "none":
        return dataset
    from lerobot_lang.augment.asor import augment_asor

    return augment_asor(dataset, dataset.with_name("dataset_asor"), sprites="sim", seed=cfg.seed + round_,
                        repo_id=f"local/dagger_round_{round_}_asor",
                        command=f"lerobot-lang dagger: ASOR streams of {dataset}").out


def _train(cfg: DaggerConfig, checkpoint: Path, dataset: Path, out: Path, log=print) -> Path:
    argv = [str(Path(sys.executable).parent / "lerobot-train"), *_start_from(checkpoint, cfg.steps, log),
            f"--dataset.repo_id=local/{dataset.parent.name}", f"--dataset.root={dataset}", "--dataset.video_backend=pyav",
            f"--save_freq={cfg.steps}", "--env_eval_freq=0", "--num_workers=0",
            f"--seed={cfg.seed + 1000}", "--policy.push_to_hub=false", "--policy.device=cpu", f"--output_dir={out}",
            *cfg.train_args]
    log_file = out.with_name("train.log")
    with log_file.open("w") as handle:
        done = subprocess.run(argv, check=False, stdout=handle, stderr=subprocess.STDOUT, env={**os.environ, "HF_HUB_OFFLINE": "1"})
    trained = out / "checkpoints" / "last" / "pretrained_model"
    if done.returncode != 0 or not (trained / "config.json").is_file():
        tail = "\n".join(log_file.read_text().splitlines()[-15:])
        raise Failure(f"lerobot-train exited {done.returncode} in {out} (log: {log_file})", details=tail)
    return trained


def _start_from(checkpoint: Path, steps: int, log=print) -> list[str]:
    """lerobot-train flags that go on from ``checkpoint`` for ``steps`` more steps: a resume of its
    training state (the saved normaliser kept), else a ``--policy.path`` fine-tune (module doc)."""
    from lerobot.utils.constants import TRAINING_STATE_DIR, TRAINING_STEP

    step_file = checkpoint.parent / TRAINING_STATE_DIR / TRAINING_STEP
    if (checkpoint / "train_config.json").is_file() and step_file.is_file():
        done = int(json.loads(step_file.read_text())["step"])
        return [f"--config_path={checkpoint / 'train_config.json'}", "--resume=true", f"--steps={done + steps}"]
    log(f"{checkpoint}: no {TRAINING_STATE_DIR}/ beside it, so it is fine-tuned with --policy.path: lerobot then "
        "replaces its normaliser stats by the new dataset's raw min/max (our shared, widened range is lost)")
    return [f"--policy.path={checkpoint}", f"--steps={steps}"]


def _evaluate(cfg: DaggerConfig, build: dict, checkpoint: Path, out: Path) -> float | None:
    if cfg.eval_episodes == 0:
        return None
    from lerobot_lang.bench import bench_lp

    h, w = build["camera_size"]
    tables = bench_lp(checkpoint, out, ["benign"], build["task"], cfg.eval_episodes, batch_size=1,
                      policy_args=[f"--env.observation_height={h}", f"--env.observation_width={w}"],
                      command=f"lerobot-lang dagger (evaluation of {checkpoint})")
    return float(tables["benign"]["success"])


def _policy_share(records: list) -> float:
    from lerobot_lang.envs.episode import ACTOR_FEATURE, ACTOR_POLICY

    actors = np.concatenate([r.frames[ACTOR_FEATURE].reshape(-1) for r in records])
    return float(np.mean(actors == ACTOR_POLICY))


def _episode_count(root: Path) -> int:
    from lerobot_lang.sidecar import read_episode_entries

    return len(read_episode_entries(root))


def _publish_copy(dataset: Path, out: Path) -> None:
    out = prepare_output(out, overwrite=True)
    with workspace_for(out) as workspace:
        shutil.copytree(dataset, workspace / "dataset")
        publish(workspace / "dataset", out, workspace, overwrite=True)


def _save_progress(cfg: DaggerConfig, rows: list[dict]) -> None:
    tmp = cfg.work / (PROGRESS_FILE + ".tmp")
    tmp.write_text(json.dumps({"run": cfg.run_record(), "rounds": rows}, indent=1) + "\n")
    tmp.replace(cfg.work / PROGRESS_FILE)
    success_plot(rows, cfg.work / "success.png")


def success_plot(rows: list[dict], path: Path) -> None:
    """Success of the policy alone, and of the round's mixed rollouts, against the round."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.5, 3))
    evals = [(r["round"], r["eval_success"]) for r in rows if r["eval_success"] is not None]
    mixed = [(r["round"], r["rollout_success"]) for r in rows if r["rollout_success"] is not None]
    if evals:
        ax.plot(*zip(*evals, strict=True), "o-", label="policy alone (bench, benign)")
    if mixed:
        ax.plot(*zip(*mixed, strict=True), "s--", label="rollouts (expert w.p. beta)")
    ax.set(xlabel="DAgger round", ylabel="success", ylim=(-0.02, 1.02), xticks=[r["round"] for r in rows])
    if evals or mixed:
        ax.legend(fontsize=7)
    fig.tight_layout()
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    tmp.replace(path)


def _pct(value: float | None) -> str:
    return "not evaluated" if value is None else f"{value:.0%} successful"
