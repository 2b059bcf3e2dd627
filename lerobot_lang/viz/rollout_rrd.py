"""A bench rollout (``<record_dir>/rollouts/rollout-<seed>.npz``, see ``lerobot_lang.envs.recording``) as an ``.rrd``.

The layout and timelines match ``lerobot-lang viz`` (``rerun_episode``): the camera at
``observation.images.top`` with its detection boxes, ``state`` and ``action`` plots (the action is
what the policy chose in the closed loop), the command and any change of command as
``language/*`` text logs, and, given the policy, its attention per detection row, its phase and its
prediction re-computed from the recorded observations (``action/pred``; it equals the executed
action up to MC-dropout noise, since the policy saw exactly these observations).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from lerobot_lang.tasks import CONTROL_HZ as ENV_FPS
from lerobot_lang.viz.rerun_episode import (
    _log_detections,
    _log_language,
    _log_series,
    _set_frame,
)

CAMERA = "observation.images.top"
JOINT_NAMES = ["shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3", "gripper"]


def load_rollout(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as data:
        rollout = {key: data[key] for key in data.files}
    rollout["meta"] = json.loads(str(rollout["meta"]))
    return rollout


def rollout_to_rrd(path: Path, out: Path, policy_path: Path | None = None) -> Path:
    """Write the rollout at ``path`` to the ``.rrd`` file ``out`` and return ``out``."""
    import rerun as rr
    import rerun.blueprint as rrb

    rollout = load_rollout(Path(path))
    sentences = [str(s) for s in rollout["sentences"]]
    replay = None
    if policy_path is not None:
        from lerobot_lang.viz.policy_replay import replay_observations

        objects = rollout["objects"].reshape(len(sentences), -1)  # (T, 30); older rollouts saved (T, 6, 5)
        replay = replay_observations(policy_path, {"observation.state": rollout["state"],
                                                   "observation.objects": objects,
                                                   CAMERA: rollout["frames"]}, sentences)
    timestamps = np.arange(len(sentences)) / ENV_FPS
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    rr.init(f"lerobot_lang/rollout-{rollout['meta']['seed']}", spawn=False)
    rr.save(str(out))
    for t, frame in enumerate(rollout["frames"]):
        _set_frame(rr, t, timestamps)
        rr.log(CAMERA, rr.Image(frame))
    attention = None if replay is None else replay.attention
    _log_detections(rr, CAMERA, rollout["objects"], rollout["frames"].shape[1:], timestamps, attention)
    _log_series(rr, "state", rollout["state"], JOINT_NAMES, timestamps)
    _log_series(rr, "action", rollout["actions"], JOINT_NAMES, timestamps)
    _log_series(rr, "next.success", rollout["success"][:, None].astype(np.float32), ["success"], timestamps)
    _log_language(rr, language_entry(rollout), timestamps)
    if replay is not None:
        _log_series(rr, "action/pred", replay.actions, [f"pred_{n}" for n in JOINT_NAMES], timestamps)
        if replay.attention is not None:
            for t, weights in enumerate(replay.attention):
                _set_frame(rr, t, timestamps)
                rr.log("attention", rr.BarChart(weights))
        if replay.phase is not None:
            _log_series(rr, "policy/phase", replay.phase[:, None], ["phase"], timestamps)
    views = [rrb.Vertical(rrb.Spatial2DView(origin=CAMERA, name="top"), rrb.TextLogView(origin="language")),
             rrb.Vertical(rrb.TimeSeriesView(origin="action"), rrb.TimeSeriesView(origin="state"),
                          *([rrb.BarChartView(origin="attention")] if attention is not None else []),
                          rrb.TextDocumentView(origin="language/spec", name="task spec"))]
    rr.send_blueprint(rrb.Blueprint(rrb.Horizontal(*views)))
    rr.get_global_data_recording().flush()
    rr.disconnect()
    return out


def language_entry(rollout: dict) -> dict:
    """The command at frame 0 and every later change of command (interjection or LP's second sub-task command)."""
    sentences = [str(s) for s in rollout["sentences"]]
    changes = [{"frame": t, "text": s} for t, s in enumerate(sentences) if t and s != sentences[t - 1]]
    return {"task": sentences[0], "interjections": changes, "spec": rollout["meta"]["spec"]}
