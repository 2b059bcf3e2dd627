"""lang_tabletop: registration, gymnasium contract, protocols, bad input, scripted expert."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from lerobot_lang.envs import GYM_ID, TASKS, LangTabletopEnv, Protocol, parse_protocols
from lerobot_lang.envs.expert import ExpertController
from lerobot_lang.envs.rollout import collect_episode
from lerobot_lang.envs.sim import PhysicsUnstable
from lerobot_lang.language import ObjectSpec, parse_command
from lerobot_lang.language.vocab import HELDOUT_WORDS


def test_env_config_is_registered_after_plugin_discovery():
    from lerobot.envs.configs import EnvConfig
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    assert "lang_tabletop" in EnvConfig.get_known_choices()


@pytest.mark.parametrize("task", TASKS)
def test_gymnasium_check_env(task):
    env = gym.make(GYM_ID, task=task)
    check_env(env.unwrapped, skip_render_check=False)
    env.close()


def test_lerobot_make_env_meets_eval_contract():
    from lerobot.envs import make_env, make_env_config
    from lerobot.envs.utils import preprocess_observation

    cfg = make_env_config("lang_tabletop", task="pick", clutter=1)
    vec = make_env(cfg, n_envs=2)["lang_tabletop"][0]
    obs, _ = vec.reset(seed=[0, 1])
    assert vec.call("_max_episode_steps")[0] == 200
    assert all(isinstance(t, str) and t for t in vec.call("task_description"))
    assert vec.call("render")[0].shape == (128, 128, 3)
    batch = preprocess_observation(obs)
    assert set(batch) == {"observation.images.top", "observation.state", "observation.objects"}
    assert batch["observation.objects"].shape == (2, 30) and cfg.features["objects"].shape == (30,)
    assert all(k in cfg.features_map for k in cfg.features)
    vec.close()


def test_sentence_names_the_target_and_objects_rows_are_lp_style():
    env = LangTabletopEnv("pick")
    obs, info = env.reset(seed=3)
    parsed = parse_command(env.task_description, env.scene)
    assert parsed.target_index == env.task_spec.target_index == info["target_index"]
    assert obs["objects"].shape == (30,) == env.observation_space["objects"].shape  # 6 rows of 5, flat
    rows = obs["objects"].reshape(6, 5)
    n = len(env.scene)
    assert set(rows[:n, 0].astype(int)) == {o.class_id for o in env.scene}
    assert (rows[:n, 3] > rows[:n, 1]).all() and (rows[:n, 4] > rows[:n, 2]).all()  # ymax > ymin, xmax > xmin
    assert (rows[n:] == 0).all()
    env.close()


def test_reset_is_deterministic_per_seed():
    a, b = LangTabletopEnv("pick_pour"), LangTabletopEnv("pick_pour")
    oa, _ = a.reset(seed=11)
    ob, _ = b.reset(seed=11)
    assert a.task_description == b.task_description
    np.testing.assert_array_equal(oa["pixels"]["top"], ob["pixels"]["top"])
    a.close(), b.close()


def test_scene_seeds_replay_the_scenes_of_a_datasets_expert_seeds():
    from lerobot_lang.envs.configs import LangTabletopEnvConfig

    seeds = [912345, 77]
    assert LangTabletopEnvConfig(task="pick", scene_seeds=seeds).gym_kwargs["scene_seeds"] == seeds
    replay, plain = LangTabletopEnv("pick", camera_size=(32, 32), scene_seeds=seeds), LangTabletopEnv("pick", camera_size=(32, 32))
    try:
        for k in (0, 1, 2, 3):  # eval seed k -> scene_seeds[k % 2]
            a, _ = replay.reset(seed=k)
            b, _ = plain.reset(seed=seeds[k % 2])
            assert replay.task_description == plain.task_description
            np.testing.assert_array_equal(a["objects"], b["objects"])
            np.testing.assert_array_equal(a["pixels"]["top"], b["pixels"]["top"])
        assert not np.array_equal(replay.reset(seed=0)[0]["objects"], plain.reset(seed=0)[0]["objects"])
    finally:
        replay.close()
        plain.close()


def test_nan_action_is_rejected_and_out_of_range_is_clipped():
    env = LangTabletopEnv("pick")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.full(7, np.nan))
    with pytest.raises(ValueError, match="7 values"):
        env.step(np.zeros(3))
    obs, *_ = env.step(np.array([100.0, 0, 0, 0, 0, 0, 5.0]))
    assert obs["agent_pos"][6] <= 1.0
    env.close()


def test_physics_blow_up_is_reported_and_reset_recovers(monkeypatch):
    env = LangTabletopEnv("pick")
    env.reset(seed=0)

    def explode(action):
        raise PhysicsUnstable("test")

    monkeypatch.setattr(env.sim, "step", explode)
    _, _, terminated, _, info = env.step(np.zeros(7))
    assert terminated and info["physics_unstable"]
    obs, info = env.reset(seed=1)
    assert not info["physics_unstable"] and np.isfinite(obs["agent_pos"]).all()
    env.close()


def test_protocol_parsing_and_errors():
    p = parse_protocols(["clutter=3", "disturbance=knock", "illumination", "vocabulary=heldout", "interjection",
                         "visual_distractor"])
    assert p == Protocol(clutter=3, disturbance="knock", illumination=True, vocabulary="heldout", interjection=True,
                         visual_distractor=True)
    assert parse_protocols(["disturbance=push"]).disturbance == "push"
    for bad in (["shaking"], ["clutter=x"], ["disturbance=shake"], ["vocabulary=klingon"], ["illumination=2"]):
        with pytest.raises(ValueError):
            parse_protocols(bad)


def test_clutter_illumination_and_heldout_protocols():
    plain, env = LangTabletopEnv("pick"), LangTabletopEnv("pick", protocol=dict(clutter=3, illumination=True, vocabulary="heldout"))
    o_plain, _ = plain.reset(seed=5)
    obs, _ = env.reset(seed=5)
    assert len(env.scene) == len(plain.scene) + 3
    assert sum(o.kind not in ("cup", "bowl") for o in env.scene) == 3
    assert not np.array_equal(env.sim.model.light_diffuse, plain.sim.model.light_diffuse)
    words = set(env.task_description.split())
    heldout = {w for w in HELDOUT_WORDS.values() if " " not in w}
    assert words & heldout or "a bit" in env.task_description or " all " in f" {env.task_description} "
    plain.close(), env.close()


def test_interjection_changes_the_command_mid_episode_and_expert_follows():
    rec = collect_episode("pick", seed=2, protocol=Protocol(interjection=True))
    assert rec.success and len(rec.interjections) == 1
    event = rec.interjections[0]
    assert 0 < event.frame < rec.length
    assert rec.spec["final"]["target_index"] != rec.spec["target_index"]
    scene = [ObjectSpec(**{k: o[k] for k in ("kind", "color", "size", "shape")}) for o in rec.spec["scene"]]
    before, after = (s for s in rec.subtasks if s.start < event.frame), (s for s in rec.subtasks if s.start >= event.frame)
    assert all(parse_command(s.text, scene).target_index == rec.spec["target_index"] for s in before)
    assert all(parse_command(s.text, scene).target_index == rec.spec["final"]["target_index"] for s in after)


@pytest.mark.parametrize("disturbance", ["move", "knock", "push"])
def test_expert_recovers_from_disturbance(disturbance):
    rec = collect_episode("pick", seed=4, protocol=Protocol(disturbance=disturbance))
    assert rec.success and rec.info["replans"] >= 1 and rec.info["disturbed"]


def test_push_disturbance_moves_the_cup_away_as_the_gripper_closes():
    env = LangTabletopEnv("pick", protocol=Protocol(disturbance="push"), terminate_on_success=False)
    env.reset(seed=4)
    expert = ExpertController(env)
    before = env.sim.object_pos(env.cup_index)[:2].copy()
    while env.events:
        _, _, _, _, info = env.step(expert.act()[0])
    moved = env.sim.object_pos(env.cup_index)[:2] - before
    assert info["disturbed"] and 0.06 < np.linalg.norm(moved) < 0.11
    assert env.sim.gripper >= 0.1 and env.sim.held is None
    assert moved @ before > 0  # pushed away from the robot's base, never under the arm
    env.close()


def test_visual_distractor_crosses_the_view_without_touching_anything():
    from lerobot_lang.envs.scene import gorilla_position

    env = LangTabletopEnv("pick", protocol=Protocol(visual_distractor=True))
    env.reset(seed=3)
    path = env.sim.layout.extra["gorilla"]
    gorilla = env.sim.model.geom("gorilla")
    assert gorilla.contype[0] == 0 and gorilla.conaffinity[0] == 0
    assert gorilla_position(path, path["t0"] - 1)[0] > 5  # parked out of view before and after its crossing
    objects_before = [env.sim.object_pos(k).copy() for k in range(len(env.scene))]
    frames = {}
    for _ in range(path["t0"] + path["steps"] // 2):
        obs, *_ = env.step(env.home.tolist() + [0.0])  # the arm holds still at home
        frames[env.t] = obs["pixels"]["top"].astype(int)
    assert np.abs(frames[env.t] - frames[1]).mean() > 2  # the box is in the picture mid-crossing
    for k, pos in enumerate(objects_before):
        np.testing.assert_allclose(env.sim.object_pos(k), pos, atol=2e-3)
    env.close()


@pytest.mark.parametrize("task", TASKS)
def test_expert_succeeds_with_smooth_joint_paths(task):
    rec = collect_episode(task, seed=1)
    assert rec.success, rec.info
    joints = rec.frames["action"][:, :6]
    assert np.abs(np.diff(joints, axis=0)).max() < 0.2  # rad per 50 ms step: no joint jumps
    tracking = np.abs(rec.frames["observation.state"][1:, :6] - rec.frames["action"][:-1, :6]).max()
    assert tracking < 0.1
    assert len(rec.task_aug) >= 5 and rec.task not in rec.task_aug
    assert rec.subtasks and rec.subtasks[0].start == 0 and rec.subtasks[-1].end == rec.length


def test_pour_amounts_differ_and_land_in_the_bowl():
    counts = {}
    for amount in ("little", "all"):
        env = LangTabletopEnv("pour", terminate_on_success=False)
        env.reset(seed=0)
        env.task_spec.amount = amount
        expert = ExpertController(env)
        while not expert.done:
            *_, info = env.step(expert.act()[0])
        counts[amount] = info["balls_dropped"]
        assert info["is_success"] and info["balls_in_target"] > 0.5 * info["balls_dropped"]
        env.close()
    assert 0 < counts["little"] < counts["all"]


def test_env_records_seeded_episodes_for_metrics(tmp_path):
    from lerobot_lang.envs.recording import read_episodes

    env = LangTabletopEnv("pick", record_dir=str(tmp_path), terminate_on_success=False)
    for seed in (3, None, 4):
        env.reset(seed=seed)
        expert = ExpertController(env)
        for _ in range(5 if seed == 4 else 200):
            if expert.done:
                break
            env.step(expert.act()[0])
    env.close()
    episodes = read_episodes(tmp_path)
    assert [e["seed"] for e in episodes] == [3, 4]  # the unseeded auto-reset episode is not written
    first = episodes[0]
    assert first["success"] and first["length"] == len(first["joints"]) == len(first["infos"])
    assert first["spec"]["target_index"] == first["infos"][-1]["target_index"] and len(first["tcp"][0]) == 3
    assert episodes[1]["length"] == 5 and not episodes[1]["success"]


def test_pick_pour_subtask_commands_switch_after_the_pick():
    env = LangTabletopEnv("pick_pour", subtask_commands=True, terminate_on_success=False)
    env.reset(seed=0)
    first = env.task_description
    assert parse_command(first, env.scene).action == "pick"
    expert = ExpertController(env)
    while not env.pick_done:
        env.step(expert.act()[0])
    second = env.task_description
    assert parse_command(second, env.scene).action == "pour"
    assert parse_command(second, env.scene).target_index == env.task_spec.bowl_index
    env.close()
