"""VLN-BERT's shaped reward (seed 004 B.5) for lang_tabletop: hand-computed cases and the real env."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from lerobot_lang.envs import LangTabletopEnv
from lerobot_lang.envs.reward_shaping import (
    RewardThresholds,
    ShapedRewardWrapper,
    final_reward,
    miss_penalty,
    progress_reward,
    shaped_reward,
)


def test_progress_reward_sign_follows_the_distance_to_the_target():
    assert progress_reward(0.30, 0.20, 1e-4) == 1.0  # closer
    assert progress_reward(0.20, 0.30, 1e-4) == -1.0  # further away
    assert progress_reward(0.20, 0.20 + 5e-5, 1e-4) == 0.0  # holding still (grasping)


def test_miss_penalty_when_departing_from_within_the_miss_radius():
    assert miss_penalty(0.01, 0.015, 0.02) == pytest.approx(-2.0 * (1.0 - 0.5))  # eq. 10, rescaled
    assert miss_penalty(0.0, 0.001, 0.02) == pytest.approx(-2.0)
    assert miss_penalty(0.03, 0.04, 0.02) == 0.0  # was never near
    assert miss_penalty(0.01, 0.005, 0.02) == 0.0  # still approaching


def test_final_reward_pays_path_fidelity_only_on_success():
    assert final_reward(0.30, True, 0.5, 0.05) == pytest.approx(3.0)  # +2 + 2 nDTW
    assert final_reward(0.03, False, 0.25, 0.05) == pytest.approx(2.5)  # ends within the stop radius
    assert final_reward(0.30, False, 0.9, 0.05) == -2.0


def test_move_and_stop_rewards_combine_as_eq_11():
    reward, terms = shaped_reward(0.012, 0.018, 0.40, 0.35, episode_end=False, success=False)
    assert terms == pytest.approx({"progress": -1.0, "path": -0.05, "miss": -2.0 * (1 - 0.6), "final": 0.0})
    assert reward == pytest.approx(-1.0 - 0.05 - 0.8)
    reward, terms = shaped_reward(0.30, 0.20, 0.40, 0.35, episode_end=True, success=True)
    assert terms["progress"] == terms["path"] == terms["miss"] == 0.0 and reward == pytest.approx(2.7)


class ScriptedArm:
    """A stand-in for ``TabletopSim``: the TCP moves along a given path."""

    def __init__(self, path):
        self.path, self.t = path, 0

    def tcp(self):
        return np.asarray(self.path[self.t], dtype=np.float64)


class ScriptedEnv(gym.Env):
    """Steps through given TCP positions and TCP-to-target distances."""

    observation_space = spaces.Box(-1, 1, (1,))
    action_space = spaces.Box(-1, 1, (1,))

    def __init__(self, path, distances, success_at=None):
        self.sim, self.distances, self.success_at = ScriptedArm(path), distances, success_at

    def reset(self, *, seed=None, options=None):
        self.sim.t = 0
        return np.zeros(1), {"tcp_to_target": self.distances[0]}

    def step(self, action):
        self.sim.t += 1
        success = self.sim.t == self.success_at
        return np.zeros(1), float(success), success, False, {"tcp_to_target": self.distances[self.sim.t],
                                                             "is_success": success}


REFERENCE = [[0.0, 0, 0], [0.1, 0, 0], [0.2, 0, 0]]


def test_wrapper_rewards_progress_and_the_ndtw_change_by_hand():
    env = ShapedRewardWrapper(ScriptedEnv(REFERENCE, [0.3, 0.2, 0.015]), max_steps=2)
    env.reset(options={"reference_path": REFERENCE})
    # nDTW = exp(-DTW / (|R| d_th)), d_th = 0.1 m, |R| = 3. Start: [0] vs R costs 0 + 0.1 + 0.2 = 0.3.
    assert env._ndtw == pytest.approx(math.exp(-0.3 / 0.3))
    _, reward, terminated, truncated, info = env.step(np.zeros(1))
    # [0, 0.1] vs R: 0 + 0 + 0.1 (0.2 matched to 0.1) = 0.1; the arm got 0.1 m closer.
    assert info["ndtw"] == pytest.approx(math.exp(-0.1 / 0.3))
    assert reward == pytest.approx(1.0 + math.exp(-0.1 / 0.3) - math.exp(-1.0))
    assert not (terminated or truncated) and info["env_reward"] == 0.0
    _, reward, terminated, truncated, info = env.step(np.zeros(1))
    # Time limit: the stop reward, within 5 cm of the target, path identical to the demo (nDTW 1).
    assert truncated and info["ndtw"] == pytest.approx(1.0) and reward == pytest.approx(2.0 + 2.0 * 1.0)


def test_wrapper_penalises_a_miss_and_a_failed_stop():
    path = [[0.0, 0, 0], [0.0, 0, 0], [0.0, 0, 0]]
    env = ShapedRewardWrapper(ScriptedEnv(path, [0.01, 0.03, 0.3]), max_steps=2)
    env.reset(options={"reference_path": path})
    _, reward, *_, info = env.step(np.zeros(1))
    assert info["reward_miss"] == pytest.approx(-2.0 * (1.0 - 0.01 / 0.02)) and info["reward_path"] == 0.0
    assert reward == pytest.approx(-1.0 - 1.0)
    _, reward, _, truncated, info = env.step(np.zeros(1))
    assert truncated and reward == -2.0 and info["reward_final"] == -2.0


def test_success_ends_the_episode_with_the_stop_reward():
    env = ShapedRewardWrapper(ScriptedEnv(REFERENCE, [0.3, 0.2, 0.1], success_at=1),
                              thresholds=RewardThresholds(stop_radius=0.01))
    env.reset(options={"reference_path": REFERENCE})
    _, reward, terminated, _, info = env.step(np.zeros(1))
    assert terminated and reward == pytest.approx(2.0 + 2.0 * math.exp(-0.1 / 0.3)) and info["env_reward"] == 1.0


def test_reset_without_seed_or_reference_is_refused():
    env = ShapedRewardWrapper(ScriptedEnv(REFERENCE, [0.3, 0.2, 0.1]))
    with pytest.raises(ValueError, match="needs a seed"):
        env.reset()


def test_lang_tabletop_with_the_expert_reference():
    env = ShapedRewardWrapper(LangTabletopEnv("pick", camera_size=(16, 16)), max_steps=3)
    try:
        obs, info = env.reset(seed=3)
        assert np.allclose(env.reference_path[0], env.path[0], atol=1e-5)  # the demo starts where the arm is
        assert len(env.reference_path) > 20
        for _ in range(3):
            obs, reward, terminated, truncated, info = env.step(obs["agent_pos"])
        assert truncated and info["reward_final"] in (-2.0, pytest.approx(2.0 + 2.0 * info["ndtw"]))
        assert 0.0 < info["ndtw"] <= 1.0 and {"env_reward", "tcp_to_target", "reward_progress"} <= set(info)
    finally:
        env.close()
