"""One LanguagePolicies interaction (a pick or a pour) reduced to what LP's metrics need.

LP evaluates every test task as two separate interactions, a pick and a pour (seed-systems-facts
§1.8, ``val_model_vrep.py``). :class:`InteractionResult` holds one of them; :func:`from_env_infos`
builds it from the per-step ``info`` dicts of a ``lang_tabletop`` rollout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_lang.language import AMOUNTS

KINDS = ("pick", "pour")
N_JOINTS = 6


@dataclass(eq=False)
class InteractionResult:
    """The outcome of one pick or pour.

    ``detected``: the closest object at the grasp (pick) / first ball drop (pour) is the target.
    ``tcp_to_target`` (m): the TCP–target distance at that same moment, which is when LP measures it
    (``_getTargetPosition``), or at the last step if the moment never came (LP drops such interactions
    from every metric; we keep them as failures).
    ``amount``: "little" / "all" for pours, None for picks. ``features``: the description-feature code
    of the target ("None", "C", "S", "F", "C+S", ...). ``planned`` (T1, >=6) and ``executed`` (T2, >=6):
    joint trajectories in rad for MAE (only the first 6 columns are used); None if not recorded.
    ``attended``: the policy's attention argmax, when it was given the interaction's (last) command,
    was the target's detection row; None for a policy without attention or an interaction that got
    no command of its own (a pick_pour's pour under one combined sentence).
    """

    task_id: str
    kind: str
    success: bool
    detected: bool
    tcp_to_target: float
    features: str = "None"
    amount: str | None = None
    balls_dropped: int = 0
    balls_in_target: int = 0
    planned: np.ndarray | None = None
    executed: np.ndarray | None = None
    attended: bool | None = None

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, not {self.kind!r}")
        if self.amount is not None and self.amount not in AMOUNTS:
            raise ValueError(f"amount must be one of {AMOUNTS} or None, not {self.amount!r}")
        self.success, self.detected = bool(self.success), bool(self.detected)
        self.tcp_to_target = float(self.tcp_to_target)
        self.balls_dropped, self.balls_in_target = int(self.balls_dropped), int(self.balls_in_target)
        self.planned = _joint_trajectory(self.planned, "planned")
        self.executed = _joint_trajectory(self.executed, "executed")

    def to_dict(self) -> dict:
        """JSON-ready dict (trajectories as nested lists)."""
        out = dict(vars(self))
        for key in ("planned", "executed"):
            out[key] = None if out[key] is None else out[key].tolist()
        return out

    @classmethod
    def from_dict(cls, data: dict) -> InteractionResult:
        return cls(**data)


def _joint_trajectory(value, name: str) -> np.ndarray | None:
    if value is None:
        return None
    array = np.asarray(value, dtype=np.float64)
    if array.ndim != 2 or array.shape[0] == 0 or array.shape[1] < N_JOINTS:
        raise ValueError(f"{name} must be a (T>0, >={N_JOINTS}) joint trajectory, got shape {array.shape}")
    return array


def from_env_infos(kind: str, infos: list[dict], spec: dict, planned=None, executed=None, *,
                   task_id: str) -> InteractionResult:
    """Build the ``kind`` interaction of a ``lang_tabletop`` rollout from its per-step ``info`` dicts.

    ``spec`` is the episode's TaskSpec dict (``env.task_spec.to_dict()``); it gives the target's
    description features and the pour amount. ``task_id`` pairs a task's pick and pour for Seq.
    Works on ``pick`` and ``pour`` episodes and on either half of a ``pick_pour`` episode:

    - success: pick = any step's ``pick_done`` (the env's latched pick success, which is
      ``is_success`` on a pick episode; LP instead asks that the cup still be held at the end);
      pour = any step's ``is_success`` (as lerobot-eval counts it).
    - detected: the latched ``closest_at_grasp`` (pick) / ``closest_at_drop`` (pour) equals the target
      at the end of the interaction (after any interjection).
    - ``balls_dropped`` / ``balls_in_target``: the last step's counts (pours only).
    """
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, not {kind!r}")
    if not infos:
        raise ValueError("infos is empty")
    if kind == "pick":
        return _pick_from_infos(infos, spec, planned, executed, task_id)
    return _pour_from_infos(infos, spec, planned, executed, task_id)


def _pick_from_infos(infos, spec, planned, executed, task_id) -> InteractionResult:
    # Until the pick is done the env's target is the cup; in pick_pour it then becomes the bowl.
    before_pick = [i for i in infos if not i["pick_done"]] or infos
    target = before_pick[-1]["target_index"]
    return InteractionResult(
        task_id=task_id,
        kind="pick",
        success=any(i["pick_done"] for i in infos),
        detected=infos[-1]["closest_at_grasp"] == target,
        tcp_to_target=_distance_at_latch(before_pick, "closest_at_grasp"),
        features=spec["features"]["target"],
        planned=planned,
        executed=executed,
    )


def _pour_from_infos(infos, spec, planned, executed, task_id) -> InteractionResult:
    last = infos[-1]
    role = "bowl" if spec["action"] == "pick_pour" else "target"
    return InteractionResult(
        task_id=task_id,
        kind="pour",
        success=any(i["is_success"] for i in infos),
        detected=last["closest_at_drop"] == last["target_index"],
        tcp_to_target=_distance_at_latch(infos, "closest_at_drop"),
        features=spec["features"][role],
        amount=spec["amount"],
        balls_dropped=int(last["balls_dropped"]),
        balls_in_target=int(last["balls_in_target"]),
        planned=planned,
        executed=executed,
    )


def _distance_at_latch(infos: list[dict], latch: str) -> float:
    """LP's distance at the first step whose ``latch`` is set (!= -1), else at the last step."""
    at = next((i for i in infos if i[latch] != -1), infos[-1])
    # LP's Dst is planar (facts §1.8); the env reports it as ``lp_distance_xy`` (older infos: 3-D).
    return float(at.get("lp_distance_xy", at["tcp_to_target"]))
