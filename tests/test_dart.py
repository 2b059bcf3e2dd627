"""DART demos (``build sim --expert-noise``): noisy executed actions, the expert's clean corrections as labels."""

from __future__ import annotations

import numpy as np
import pytest

from dataset_builders.sim import BuildInputError, build_sim
from lerobot_lang.envs.expert import DRIFT_REPLAN_TOLERANCE, ExpertController, plan_pick
from lerobot_lang.envs.rollout import dart_action
from lerobot_lang.envs.tabletop import LangTabletopEnv
from lerobot_lang.hub import describe_dataset
from lerobot_lang.sidecar import read_build, read_episode_entries


def test_dart_noise_is_gaussian_on_the_arm_joints_and_leaves_the_gripper_clean():
    action = np.array([0.1, -0.2, 0.3, 0.0, 1.5, -0.4, 0.7], dtype=np.float32)
    rng = np.random.default_rng(0)
    executed = np.stack([dart_action(action, 0.03, rng) for _ in range(4000)])
    noise = executed - action
    assert np.all(noise[:, 6] == 0) and np.abs(noise[:, :6].mean(0)).max() < 3e-3
    np.testing.assert_allclose(noise[:, :6].std(0), 0.03, rtol=0.06)
    assert dart_action(action, 0.0, rng) is action


def test_a_dart_label_is_the_experts_action_replanned_at_the_perturbed_state():
    env = LangTabletopEnv("pick", camera_size=(32, 32), cameras=(), terminate_on_success=False)
    try:
        env.reset(seed=3)
        expert = ExpertController(env, replan_on_drift=True)
        for _ in range(4):  # into the approach
            env.step(expert.act()[0])
        assert expert.primitive == "approach"
        q = env.sim.state()[:6].astype(np.float64)
        pushed = q + np.array([0.0, DRIFT_REPLAN_TOLERANCE + 0.08, 0.0, 0.0, 0.0, -0.05])
        env.sim.set_arm(pushed, env.sim.gripper)  # the drift a run of noisy actions could leave
        measured = env.sim.state()[:6].astype(np.float64)
        label, phase, _ = expert.act()
        replanned = plan_pick(measured, float(env.sim.gripper), env.sim.object_pos(env.cup_index)[:2]).actions()
        assert phase == "pick" and expert.replans == 1
        np.testing.assert_allclose(label, replanned[0][2], atol=1e-6)
        # below the tolerance the expert keeps its plan: its next target is already the correction
        before = [a.copy() for _, _, a in expert.queue[:3]]
        env.sim.set_arm(env.sim.state()[:6] + 0.3 * DRIFT_REPLAN_TOLERANCE, env.sim.gripper)
        np.testing.assert_array_equal(expert.act()[0], before[0])
        assert expert.replans == 1
    finally:
        env.close()


@pytest.mark.parametrize("task", ["pick", "pick_pour"])
def test_a_clean_expert_never_replans_on_its_own_tracking_lag(task):
    env = LangTabletopEnv(task, camera_size=(32, 32), cameras=(), terminate_on_success=False)
    try:
        for seed in (0, 1):
            env.reset(seed=seed)
            expert, lag = ExpertController(env, replan_on_drift=True), 0.0
            while not expert.done:
                env.step(expert.act()[0])
                lag = max(lag, expert.drift())
            assert expert.replans == 0 and 0 < lag < DRIFT_REPLAN_TOLERANCE
    finally:
        env.close()


def test_dart_build_records_its_noise_and_differs_from_the_clean_build(tmp_path):
    clean = build_sim("pick", 2, 0, tmp_path / "clean", camera_size=(32, 32), cameras=()).out
    dart = build_sim("pick", 2, 0, tmp_path / "dart", camera_size=(32, 32), cameras=(), expert_noise=0.03).out
    assert read_build(dart)["expert_noise"] == 0.03 and read_build(clean)["expert_noise"] == 0.0
    assert "--expert-noise 0.03" in read_build(dart)["command"] and "--expert-noise" not in read_build(clean)["command"]
    assert all(entry["info"]["expert_noise"] == 0.03 for entry in read_episode_entries(dart))

    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    a, b = (LeRobotDataset(f"local/{p.name}", root=p, video_backend="pyav") for p in (clean, dart))
    assert not np.array_equal(a[5]["observation.state"].numpy(), b[5]["observation.state"].numpy())  # noise moved the arm

    class Report:
        episodes, frames, checks_run = 2, len(b), ["schema"]

    assert "**Expert noise (DART):** 0.03 rad per arm joint" in describe_dataset(dart, "local/dart", Report())
    with pytest.raises(BuildInputError, match="expert_noise must be a number of radians in 0..0.2"):
        build_sim("pick", 1, 0, tmp_path / "bad", expert_noise=0.5)
    assert not (tmp_path / "bad").exists()
