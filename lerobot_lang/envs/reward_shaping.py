"""Recurrent VLN-BERT's shaped reward (seed 004 B.5, eq. 6-11; seed-systems-facts §5.3) for ``lang_tabletop``.

Per step, with D_t the TCP-to-target distance (the env's ``info["tcp_to_target"]``, metres) and P_t
the nDTW of the TCP path so far against a demonstration's TCP path (``lerobot_lang.metrics.dtw``):

* move: ``r = r_progress + (P_t - P_{t-1}) + r_miss`` with ``r_progress = +1`` if the arm got closer
  (D_t < D_{t-1}), ``-1`` if it moved away (eq. 6; the seed text writes the sign of ΔD the other
  way round, the authors' code rewards a *decreasing* distance, facts §5.3), and the miss penalty
  ``r_miss = -2 (1 - D_{t-1} / miss_radius)`` when the arm was within ``miss_radius`` and departs
  (eq. 10, VLN's 1 m radius rescaled: the bracket is 1 - D/1 m in VLN's units);
* episode end (our "stop": the env's success termination or the time limit): ``+2 + 2 P_t`` if the
  episode succeeded or ends within ``stop_radius`` of the target, else ``-2`` (eq. 7 + 9, which
  replace the move reward at the stop step, eq. 11).

Thresholds rescaled from VLN's rooms to the table (facts §5.3): success radius 3 m -> ``stop_radius``
5 cm (about a grasp tolerance), miss radius 1 m -> ``miss_radius`` 2 cm, nDTW's d_th 3 m -> the
metrics' ``DEFAULT_D_TH`` (0.1 m, see ``metrics/dtw.py``). VLN's code raises on ΔD = 0; a
manipulator often holds still (grasping), so changes below ``progress_tolerance`` earn 0.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from lerobot_lang.metrics.dtw import DEFAULT_D_TH, ndtw

STOP_REWARD = 2.0  # eq. 7: +-2
PATH_STOP_WEIGHT = 2.0  # eq. 9: 2 P_t
MISS_WEIGHT = 2.0  # eq. 10: -2 (1 - D_{t-1})


@dataclass(frozen=True)
class RewardThresholds:
    """VLN-BERT's thresholds rescaled to the tabletop (metres)."""

    stop_radius: float = 0.05
    miss_radius: float = 0.02
    progress_tolerance: float = 1e-4
    d_th: float = DEFAULT_D_TH


def progress_reward(d_prev: float, d_now: float, tolerance: float) -> float:
    """Eq. 6: +1 for getting closer, -1 for moving away, 0 for a change within ``tolerance``."""
    change = d_now - d_prev
    if abs(change) <= tolerance:
        return 0.0
    return 1.0 if change < 0 else -1.0


def miss_penalty(d_prev: float, d_now: float, miss_radius: float) -> float:
    """Eq. 10: the arm was within ``miss_radius`` of the target and departs from it."""
    if d_prev <= miss_radius and d_now > d_prev:
        return -MISS_WEIGHT * (1.0 - d_prev / miss_radius)
    return 0.0


def final_reward(d_now: float, success: bool, ndtw_now: float, stop_radius: float) -> float:
    """Eq. 7 + 9 at the episode's end: +2 + 2 nDTW when it succeeded or ends near the target, else -2."""
    if success or d_now < stop_radius:
        return STOP_REWARD + PATH_STOP_WEIGHT * ndtw_now
    return -STOP_REWARD


def shaped_reward(d_prev: float, d_now: float, p_prev: float, p_now: float, episode_end: bool, success: bool,
                  thresholds: RewardThresholds = RewardThresholds()) -> tuple[float, dict[str, float]]:
    """Eq. 11: the step's reward and its terms (``progress``, ``path``, ``miss``, ``final``)."""
    if episode_end:
        terms = {"progress": 0.0, "path": 0.0, "miss": 0.0,
                 "final": final_reward(d_now, success, p_now, thresholds.stop_radius)}
    else:
        terms = {"progress": progress_reward(d_prev, d_now, thresholds.progress_tolerance), "path": p_now - p_prev,
                 "miss": miss_penalty(d_prev, d_now, thresholds.miss_radius), "final": 0.0}
    return sum(terms.values()), terms


def expert_tcp_path(task: str, seed: int) -> np.ndarray:
    """The scripted expert's TCP path (T, 3) on the scene of ``seed`` (the demo a dataset would hold)."""
    from lerobot_lang.envs.rollout import collect_episode

    record = collect_episode(task, seed, camera_size=(16, 16))
    return tcp_path_of(record.frames["observation.state"])


def tcp_path_of(joint_states: np.ndarray) -> np.ndarray:
    """(T, 3) TCP positions of a (T, >=6) joint path, by the arm's forward kinematics."""
    from lerobot_lang.envs.expert import arm_ik

    ik = arm_ik()
    return np.stack([ik.fk(q[:6])[0] for q in joint_states])


class ShapedRewardWrapper(gym.Wrapper):
    """``lang_tabletop`` with VLN-BERT's shaped reward; the env's own reward moves to ``info["env_reward"]``.

    The reference path for nDTW is ``reset(options={"reference_path": (T, 3) array})`` or, without
    it, ``reference(seed)`` (default :func:`expert_tcp_path` for the env's task; then ``reset`` needs a
    seed). ``max_steps`` truncates the episode (the final reward is paid there). ``info`` gains
    ``ndtw`` and ``reward_<term>`` for every term of :func:`shaped_reward`.
    """

    def __init__(self, env: gym.Env, reference: Callable[[int], np.ndarray] | None = None,
                 thresholds: RewardThresholds = RewardThresholds(), max_steps: int | None = None):
        super().__init__(env)
        self.reference = reference or (lambda seed: expert_tcp_path(env.unwrapped.task, seed))
        self.thresholds = thresholds
        self.max_steps = max_steps

    def _tcp(self) -> np.ndarray:
        return np.asarray(self.env.unwrapped.sim.tcp(), dtype=np.float64)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        options = dict(options or {})
        path = options.pop("reference_path", None)
        obs, info = self.env.reset(seed=seed, options=options or None)
        if path is None:
            if seed is None:
                raise ValueError("ShapedRewardWrapper.reset needs a seed (for the expert's reference path) "
                                 "or options={'reference_path': ...}")
            path = self.reference(seed)
        self.reference_path = np.asarray(path, dtype=np.float64)
        self.path = [self._tcp()]
        self.steps = 0
        self._distance = float(info["tcp_to_target"])
        self._ndtw = ndtw(self.path, self.reference_path, self.thresholds.d_th)
        return obs, info

    def step(self, action):
        obs, env_reward, terminated, truncated, info = self.env.step(action)
        self.steps += 1
        truncated = truncated or (self.max_steps is not None and self.steps >= self.max_steps)
        self.path.append(self._tcp())
        distance = float(info["tcp_to_target"])
        path_score = ndtw(self.path, self.reference_path, self.thresholds.d_th)
        reward, terms = shaped_reward(self._distance, distance, self._ndtw, path_score, terminated or truncated,
                                      bool(info.get("is_success", False)), self.thresholds)
        self._distance, self._ndtw = distance, path_score
        info = {**info, "env_reward": env_reward, "ndtw": path_score, **{f"reward_{k}": v for k, v in terms.items()}}
        return obs, reward, terminated, truncated, info
