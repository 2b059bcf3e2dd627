"""`lerobot-lang bench lp`: recorded episodes -> LP interactions -> tables; the expert scores perfectly."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from lerobot_lang.bench import (
    markdown_table,
    path_fidelity,
    score_records,
    write_reports,
)
from lerobot_lang.envs import LangTabletopEnv
from lerobot_lang.envs.expert import ExpertController

CLI = Path(sys.executable).parent / "lerobot-lang"


def record_expert_episodes(record_dir: Path, task: str, seeds, protocol: dict | None = None) -> None:
    env = LangTabletopEnv(task, record_dir=str(record_dir), terminate_on_success=False, subtask_commands=True,
                          protocol=protocol)
    for seed in seeds:
        env.reset(seed=seed)
        expert = ExpertController(env)
        while not expert.done:
            env.step(expert.act()[0])
    env.close()


def test_the_scripted_expert_scores_perfectly_on_lp_metrics(tmp_path):
    record_expert_episodes(tmp_path / "records", "pick_pour", seeds=(1, 2))
    table = score_records(tmp_path / "records", "benign")
    assert table["episodes"] == 2
    assert table["Pick"] == table["Pour"] == table["Seq"] == table["Dtc"] == 1.0
    assert table["PIn"] > 0.5 and table["MAE"] < 0.05 and table["Dst"] < 10.0
    assert table["nDTW"] > 0.9 and table["SDTW"] == table["nDTW"] and table["disturbed"] == 0.0
    assert np.isnan(table["recovered"])  # no episode was disturbed
    write_reports({"benign": table}, tmp_path, command="test")
    saved = json.loads((tmp_path / "results.json").read_text())
    assert saved["protocols"]["benign"]["Seq"] == 1.0 and (tmp_path / "results.png").stat().st_size > 0
    assert "| Seq | 1.00 | 0.84 |" in markdown_table({"benign": table}, "test")


def test_push_episodes_count_as_disturbed_and_the_experts_recoveries_as_recovered(tmp_path):
    record_expert_episodes(tmp_path / "records", "pick", seeds=(3,), protocol={"disturbance": "push"})
    table = score_records(tmp_path / "records", "push")
    assert table["episodes"] == 1 and table["disturbed"] == 1.0 and table["recovered"] == table["success"] == 1.0


def test_path_fidelity_against_the_expert_path():
    expert = np.stack([np.linspace(0, 0.3, 31), np.zeros(31), np.zeros(31)], axis=1)
    shifted = expert + np.array([0.0, 0.1, 0.0])  # d_th = 0.1 m off at every point: nDTW = exp(-1)
    assert path_fidelity({"tcp": expert.tolist(), "success": True}, expert) == {"nDTW": 1.0, "SDTW": 1.0}
    scores = path_fidelity({"tcp": shifted.tolist(), "success": False}, expert)
    assert abs(scores["nDTW"] - np.exp(-1)) < 1e-9 and scores["SDTW"] == 0.0


def test_bench_rejects_bad_input(tmp_path):
    for extra, message in ((["--protocols", "storm"], "unknown protocol"), ([], "not a pretrained_model")):
        result = subprocess.run([str(CLI), "bench", "lp", "--policy", str(tmp_path), "--out", str(tmp_path / "o"), *extra],
                                capture_output=True, text=True, check=False)
        assert result.returncode == 2 and message in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_bench_rrd_flag_records_rollouts_with_the_policys_attention(tmp_path):
    from rerun.experimental import RrdReader
    from test_viz_policy import save_untrained_lp

    from dataset_builders.sim import build_sim

    build_sim("pick", 1, 0, tmp_path / "ds", camera_size=(32, 32))
    save_untrained_lp(tmp_path / "ds", tmp_path / "ckpt")
    out = tmp_path / "bench"
    result = subprocess.run([str(CLI), "bench", "lp", "--policy", str(tmp_path / "ckpt"), "--out", str(out),
                             "--protocols", "interjection", "--task", "pick", "--episodes", "1", "--batch-size", "1",
                             "--rrd", "1", "--policy-arg=--env.episode_length=12"],
                            capture_output=True, text=True, timeout=600, check=False)
    assert result.returncode == 0, result.stderr[-3000:]
    rrds = sorted((out / "interjection" / "rrd").glob("rollout-*.rrd"))
    assert len(rrds) == 1 and f"recording: {rrds[0].resolve()}" in result.stdout
    entities = set(RrdReader(str(rrds[0])).store().schema().entity_paths())
    assert {"/observation.images.top", "/observation.images.top/detections", "/attention", "/action/pred",
            "/policy/phase", "/language/task"} <= entities
    verify = subprocess.run([str(Path(sys.executable).parent / "rerun"), "rrd", "verify", str(rrds[0])],
                            capture_output=True, text=True, check=False)
    assert verify.returncode == 0, verify.stderr
    attention = json.loads((out / "results.json").read_text())["protocols"]["interjection"]["Att"]
    assert attention in (0.0, 1.0)  # one pick interaction, attended or not
    assert "| Att |" in (out / "results.md").read_text()


def test_attention_accuracy_scores_the_row_attended_at_each_interactions_command(tmp_path):
    """Sub-task commands: the pick's command (frame 0) and the pour's (once the cup is lifted)."""
    from lerobot_lang.bench import expert_plan, interactions
    from lerobot_lang.envs.recording import read_episodes
    from lerobot_lang.language import ObjectSpec
    from lerobot_lang.metrics import attention_accuracy

    record_expert_episodes(tmp_path / "records", "pick_pour", seeds=(1,))
    (episode,) = read_episodes(tmp_path / "records")
    pick, pour = episode["commands"]
    assert pick["frame"] == 0 and pour["frame"] > 0 and pick["text"] != pour["text"]
    spec, scene = episode["spec"], episode["spec"]["scene"]

    def row_of(command, index):
        class_ids = [round(v) for v in command["objects"][::5]]
        return class_ids.index(ObjectSpec(**scene[index]).class_id)

    right = [row_of(pick, spec["target_index"]), row_of(pour, spec["bowl_index"])]
    plan = expert_plan("pick_pour", episode["seed"], "benign")
    assert [r.attended for r in interactions(episode, plan, right)] == [True, True]
    wrong = [right[1], right[0]]  # each command's row is the other interaction's target
    results = interactions(episode, plan, wrong)
    assert [r.attended for r in results] == [False, False] and attention_accuracy(results) == 0.0
    assert [r.attended for r in interactions(episode, plan)] == [None, None]


def test_the_bench_presets_are_valid_env_protocols():
    from lerobot_lang.envs.configs import LangTabletopEnvConfig
    from lerobot_lang.tasks import BENCH_PROTOCOLS, bench_protocol, env_args

    for name, overrides in BENCH_PROTOCOLS.items():
        config = LangTabletopEnvConfig(task="pick", **overrides)
        assert config.protocol == bench_protocol(name)
        assert [arg.split("=")[0].removeprefix("--env.") for arg in env_args(name)] == list(overrides)
