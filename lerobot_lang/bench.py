"""``lerobot-lang bench lp``: a policy under each lang_tabletop protocol, scored with LP's metrics.

For every protocol it runs unmodified ``lerobot-eval`` in a subprocess with ``--env.record_dir``
(the env writes one JSON line per seeded episode: infos, joints, TCP path, see
``lerobot_lang.envs.recording``), then turns the recorded episodes into LP interactions (a
``pick_pour`` episode is a pick and a pour, as LP's sequential evaluation) and writes
``results.json``, ``results.md`` (ours beside the LP paper) and ``results.png`` (bar chart).
With ``subtask_commands`` a pick_pour episode is given as LP's two commands (pick, then pour);
otherwise as the one combined sentence the sim datasets are built with.

MAE needs LP's "planned" trajectory: the scripted expert's joint targets on the same scene (same
seed), split at the expert's pick/pour boundary. The executed trajectory is the measured joints.

``Att`` (ours, beside LP's Dtc) is the attention accuracy of a ``languagepolicies`` checkpoint: each
recorded command (with the state and detections it was first given with, see
``lerobot_lang.envs.recording``) is replayed through the checkpoint's processors, and an
interaction counts as attended when the argmax of ``last_attention`` at its last command is the
target's detection row. Dtc also counts missed grasps and pours with no drop; Att isolates the
selection.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

from lerobot_lang.envs.reward_shaping import tcp_path_of
from lerobot_lang.errors import SubprocessFailed, last_error_line
from lerobot_lang.metrics import (
    LP_PAPER,
    METRICS,
    attention_accuracy,
    from_env_infos,
    lp_table,
)
from lerobot_lang.tasks import bench_protocol, env_args

# LP's generalisation numbers (facts §1.9): Seq on new users' sentences, task completion under lighting.
PAPER_BY_PROTOCOL = {"benign": LP_PAPER, "heldout": {"Seq": 0.64, "Pour": 0.69, "Pick": 0.93}, "illumination": {"Seq": 0.62}}
EVAL_SEED = 100_000  # test scenes: far from the builder's hashed expert seeds
TABLE_KEYS = ("episodes", "success", "nDTW", "SDTW", "disturbed", "recovered",
              *METRICS[:METRICS.index("Dtc") + 1], "Att", *METRICS[METRICS.index("Dtc") + 1:])
ATTENTION_TYPES = ("languagepolicies",)  # policies whose attention is computed from state, detections and command


def eval_command(policy: Path, protocol: str, task: str, episodes: int, batch_size: int, out: Path,
                 policy_args: list[str], subtask_commands: bool = False) -> list[str]:
    bin_dir = Path(sys.executable).parent
    return [str(bin_dir / "lerobot-eval"), f"--policy.path={policy}", "--policy.device=cpu", *policy_args,
            "--env.type=lang_tabletop", f"--env.task={task}", f"--env.record_dir={out / 'records'}",
            *(subtask_command_args(policy) if subtask_commands else []), *env_args(protocol),
            f"--eval.n_episodes={episodes}", f"--eval.batch_size={batch_size}", f"--seed={EVAL_SEED}",
            f"--output_dir={out / 'eval'}"]


def subtask_command_args(policy: Path) -> list[str]:
    """LP's two commands in turn; an LP policy then starts a new run at the second (LP's Seq evaluation)."""
    lp = json.loads((policy / "config.json").read_text()).get("type") == "languagepolicies"
    return ["--env.subtask_commands=true", *(["--policy.restart_on_new_command=true"] if lp else [])]


def run_protocol(policy: Path, protocol: str, task: str, episodes: int, batch_size: int, out: Path,
                 policy_args: list[str], subtask_commands: bool = False) -> None:
    cmd = eval_command(policy, protocol, task, episodes, batch_size, out, policy_args, subtask_commands)
    result = subprocess.run(cmd, check=False, capture_output=True, text=True)
    log = out / "lerobot_eval.log"
    log.write_text(result.stdout + result.stderr)
    if result.returncode != 0:
        raise SubprocessFailed(f"lerobot-eval (protocol {protocol})", result.returncode, log,
                               last_error_line(result.stderr))


def expert_plan(task: str, seed: int, protocol: str) -> dict[str, np.ndarray]:
    """The scripted expert's joint targets on the same scene, per LP phase (LP's planned trajectory)."""
    from lerobot_lang.envs.rollout import collect_episode

    rec = collect_episode(task, seed, camera_size=(32, 32), protocol=bench_protocol(protocol))
    joints = rec.frames["action"][:, :6]
    tcp = {"tcp": tcp_path_of(rec.frames["observation.state"])}
    if task != "pick_pour":
        return {task: joints} | tcp
    boundary = next((s.start for s in rec.subtasks if s.start > 0), len(joints))
    return {"pick": joints[:boundary], "pour": joints[boundary:]} | tcp


def interactions(episode: dict, planned: dict[str, np.ndarray], attention_rows: list[int | None] | None = None) -> list:
    """LP interactions of one recorded episode (pick_pour: the pick half, then the pour half);
    ``attention_rows`` (one per recorded command) sets each interaction's ``attended``."""
    task, infos, joints = episode["task"], episode["infos"], np.asarray(episode["joints"])
    for info, ok in zip(infos, episode["successes"], strict=True):
        info["is_success"] = ok
    task_id = f"{task}-{episode['seed']}"
    if task == "pick_pour":
        split = next((t for t, i in enumerate(infos) if i["pick_done"]), len(infos) - 1) + 1
        halves = {"pick": (0, split), "pour": (split - 1, len(infos))}
    elif task in ("pick", "pour"):
        halves = {task: (0, len(infos))}
    else:
        raise ValueError(f"LP's metrics cover pick, pour and pick_pour, not {task!r}")
    results = []
    for kind, (first, end) in halves.items():
        result = from_env_infos(kind, infos[first:end], episode["spec"], planned.get(kind), joints[first:end],
                                task_id=task_id)
        if attention_rows is not None:
            commands_from = first + 1 if kind == "pour" else 0  # the pour command comes with the pick's last step
            result.attended = attended(episode, attention_rows, commands_from, end, infos[end - 1]["target_index"]
                                       if kind == "pour" else _pick_target(infos[first:end]))
        results.append(result)
    return results


def _pick_target(infos: list[dict]) -> int:
    """The pick's target: the env's target before the pick is done (then it becomes the bowl)."""
    return ([i for i in infos if not i["pick_done"]] or infos)[-1]["target_index"]


def attended(episode: dict, attention_rows: list[int | None], first: int, end: int, target: int) -> bool | None:
    """Whether the attention at the last command given in frames [first, end) was on ``target``'s row."""
    from lerobot_lang.language import ObjectSpec

    given = [(c, row) for c, row in zip(episode.get("commands", []), attention_rows, strict=True)
             if first <= c["frame"] < end]
    if not given or given[-1][1] is None:
        return None
    command, row = given[-1]
    target_class = ObjectSpec(**episode["spec"]["scene"][target]).class_id
    return round(command["objects"][row * 5]) == target_class


def command_attention_rows(loaded: tuple, episode: dict) -> list[int]:
    """The detection row (argmax of ``last_attention``) the policy attends to at each recorded command,
    computed from the state and detections it was first given with."""
    from lerobot.utils.constants import OBS_STATE

    from lerobot_lang.policies.common.constants import OBS_OBJECTS
    from lerobot_lang.viz.policy_replay import replay_observations

    rows = []
    for command in episode.get("commands", []):
        observations = {OBS_STATE: np.asarray([command["state"]], np.float32),
                        OBS_OBJECTS: np.asarray([command["objects"]], np.float32)}
        replay = replay_observations(None, observations, [command["text"]], loaded)
        rows.append(int(np.argmax(replay.attention[0])))
    return rows


def score_records(record_dir: Path, protocol: str, policy: Path | None = None) -> dict:
    """LP's table over the recorded episodes, plus nDTW / SDTW, disturbance and recovery rates, and
    (for a ``languagepolicies`` ``policy``) the attention accuracy ``Att``."""
    from lerobot_lang.envs.recording import read_episodes

    episodes = read_episodes(record_dir)
    loaded = _attention_policy(policy)
    results, fidelity = [], []
    for ep in episodes:
        plan = expert_plan(ep["task"], ep["seed"], protocol)
        results += interactions(ep, plan, command_attention_rows(loaded, ep) if loaded else None)
        fidelity.append(path_fidelity(ep, plan["tcp"]))
    table = lp_table(results)
    table["Att"] = attention_accuracy(results)
    table["episodes"] = len(episodes)
    table["success"] = float(np.mean([ep["success"] for ep in episodes])) if episodes else math.nan
    for key in ("nDTW", "SDTW"):
        table[key] = float(np.mean([f[key] for f in fidelity])) if fidelity else math.nan
    disturbed = [any(i.get("disturbed", False) for i in ep["infos"]) for ep in episodes]
    table["disturbed"] = float(np.mean(disturbed)) if episodes else math.nan
    # TFA's recovery rate (seed 001 ch. 4): successes among the episodes a disturbance actually hit.
    hit = [ep["success"] for ep, d in zip(episodes, disturbed, strict=True) if d]
    table["recovered"] = float(np.mean(hit)) if hit else math.nan
    return table


def _attention_policy(policy: Path | None) -> tuple | None:
    """The loaded checkpoint when its attention can be computed from the recorded commands, else None."""
    if policy is None or json.loads((Path(policy) / "config.json").read_text()).get("type") not in ATTENTION_TYPES:
        return None
    from lerobot_lang.viz.policy_replay import load_policy

    return load_policy(Path(policy))


def path_fidelity(episode: dict, expert_tcp: np.ndarray) -> dict[str, float]:
    """nDTW and SDTW (``lerobot_lang.metrics.dtw``, d_th 0.1 m) of the executed TCP path against the
    scripted expert's on the same scene and protocol; SDTW counts the env's own success."""
    from lerobot_lang.metrics.dtw import ndtw

    value = ndtw(episode["tcp"], expert_tcp)
    return {"nDTW": value, "SDTW": value if episode["success"] else 0.0}


def write_reports(tables: dict[str, dict], out: Path, command: str) -> None:
    (out / "results.json").write_text(json.dumps({"command": command, "protocols": tables,
                                                  "paper": PAPER_BY_PROTOCOL}, indent=1, default=float))
    (out / "results.md").write_text(markdown_table(tables, command))
    bar_chart(tables, out / "results.png")


def markdown_table(tables: dict[str, dict], command: str) -> str:
    cols = list(tables)
    lines = [f"`{command}`", "", "| metric | " + " | ".join(f"{c} (ours) | {c} (LP paper)" for c in cols) + " |",
             "|---|" + "---:|---:|" * len(cols)]
    for key in TABLE_KEYS:
        cells = []
        for c in cols:
            cells += [_fmt(tables[c].get(key)), _fmt(PAPER_BY_PROTOCOL.get(c, {}).get(key))]
        lines.append(f"| {key} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _fmt(v) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    return str(v) if isinstance(v, int) else f"{v:.2f}"


def bar_chart(tables: dict[str, dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = ["Pick", "Pour", "Seq", "Dtc", "PIn"]
    fig, ax = plt.subplots(figsize=(1.6 + 1.4 * len(keys), 3.6))
    width = 0.8 / (len(tables) + 1)
    for i, (name, table) in enumerate(tables.items()):
        ax.bar(np.arange(len(keys)) + i * width, [table.get(k, np.nan) for k in keys], width, label=name)
    ax.bar(np.arange(len(keys)) + len(tables) * width, [LP_PAPER[k] for k in keys], width, label="LP paper", color="0.6")
    ax.set_xticks(np.arange(len(keys)) + 0.4 - width / 2, keys)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("rate")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def bench_lp(policy: Path, out: Path, protocols: list[str], task: str, episodes: int, batch_size: int,
             policy_args: list[str], command: str, subtask_commands: bool = False, rrd: int = 0) -> dict[str, dict]:
    """Score ``policy`` under each protocol; with ``rrd=N``, also write ``<out>/<protocol>/rrd/rollout-<seed>.rrd``
    for the first N rollouts of each of lerobot-eval's ``batch_size`` envs."""
    from tqdm import tqdm

    extra_args = [*policy_args, *([f"--env.record_rollouts={rrd}"] if rrd else [])]
    tables = {}
    for protocol in tqdm(protocols, desc="protocols", unit="protocol"):
        proto_out = out / protocol
        proto_out.mkdir(parents=True, exist_ok=True)
        for old in [*(proto_out / "records").glob("episodes-*.jsonl"), *(proto_out / "records").glob("rollouts/*.npz")]:
            old.unlink()
        run_protocol(policy, protocol, task, episodes, batch_size, proto_out, extra_args, subtask_commands)
        tables[protocol] = score_records(proto_out / "records", protocol, policy)
        if rrd:
            write_rollout_recordings(policy, proto_out)
    write_reports(tables, out, command)
    return tables


def write_rollout_recordings(policy: Path, proto_out: Path) -> list[Path]:
    """One .rrd per saved rollout, with the policy's attention, phase and predictions replayed on it."""
    from lerobot_lang.viz.rollout_rrd import rollout_to_rrd

    return [rollout_to_rrd(npz, proto_out / "rrd" / f"{npz.stem}.rrd", policy)
            for npz in sorted((proto_out / "records" / "rollouts").glob("rollout-*.npz"))]
