"""Per-episode rollout summaries written by the env itself, so that metrics work under lerobot-eval.

``lerobot-eval`` only returns rewards and successes; LP's metrics need more (balls per bowl, the
closest object at grasp time, the executed joints, the TCP path). With ``record_dir`` set, each env
process appends one JSON line per finished episode to ``<record_dir>/episodes-<pid>.jsonl``. Its
``commands`` list holds every command the policy was given, with the observation it was first given
with (``frame``: the number of steps before it; ``text``, ``state``, ``objects``): what a one-shot
policy's attention is computed from (``lerobot-lang bench``'s attention accuracy).

Only episodes started by an explicit ``reset(seed=...)`` are written: lerobot-eval seeds every
batch of rollouts, and the unseeded auto-resets that follow a finished episode are discarded by
lerobot-eval too. An episode is flushed at the next reset and at ``close()``.

With ``rollouts=N`` the first N seeded episodes of each env instance are also saved whole, as
arrays, in ``<record_dir>/rollouts/rollout-<seed>.npz``: the camera frames, state, detections and
command each step, and the action the policy chose from them (``lerobot-lang bench --rrd`` turns
them into rerun recordings, ``lerobot_lang.viz.rollout_rrd``). Plain arrays only: no pickle.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from lerobot_lang.envs.episode import to_jsonable

SUMMARY_KEYS = ("grasped", "balls_dropped", "balls_in_target", "tcp_to_target", "lp_distance_xy", "closest_at_grasp",
                "closest_at_drop", "target_index", "pick_done", "physics_unstable", "disturbed")


class EpisodeRecorder:
    """Collects one episode's trajectory and infos; writes it as a JSON line when the episode ends."""

    def __init__(self, record_dir: str | os.PathLike, rollouts: int = 0):
        self.dir = Path(record_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.path = self.dir / f"episodes-{os.getpid()}.jsonl"
        self.current: dict | None = None
        self.rollouts_left = int(rollouts)
        self.rollout: dict[str, list] | None = None

    def start(self, seed: int | None, task: str, protocol: dict, sentence: str, spec: dict,
              observation: dict | None = None) -> None:
        self.flush()
        if seed is None:
            return
        self.current = {"seed": int(seed), "task": task, "protocol": protocol, "sentence": sentence, "spec": spec,
                        "interjections": [], "joints": [], "tcp": [], "successes": [], "infos": [], "commands": []}
        if observation is not None:
            self._command(sentence, observation)
        if self.rollouts_left > 0 and observation is not None:
            self.rollout = {"frames": [], "state": [], "objects": [], "sentences": [], "actions": [], "success": []}
            self._observe(observation, sentence)

    def step(self, joints: np.ndarray, tcp: np.ndarray, info: dict, action: np.ndarray | None = None,
             observation: dict | None = None, sentence: str = "") -> None:
        if self.current is None:
            return
        self.current["joints"].append(np.round(np.asarray(joints, dtype=float), 5).tolist())
        self.current["tcp"].append(np.round(np.asarray(tcp, dtype=float), 5).tolist())
        self.current["successes"].append(bool(info["is_success"]))
        self.current["infos"].append({k: to_jsonable(info[k]) for k in SUMMARY_KEYS})
        commands = self.current["commands"]
        if observation is not None and sentence and (not commands or commands[-1]["text"] != sentence):
            self._command(sentence, observation)
        if self.rollout is not None and action is not None and observation is not None:
            self.rollout["actions"].append(np.asarray(action, dtype=np.float32))
            self.rollout["success"].append(bool(info["is_success"]))
            self._observe(observation, sentence)

    def _command(self, sentence: str, observation: dict) -> None:
        """A new command, with the observation it is first given with (after ``frame`` steps)."""
        self.current["commands"].append({
            "frame": len(self.current["joints"]), "text": sentence,
            "state": np.round(np.asarray(observation["agent_pos"], dtype=float), 6).tolist(),
            "objects": np.round(np.asarray(observation["objects"], dtype=float), 6).tolist()})

    def _observe(self, observation: dict, sentence: str) -> None:
        self.rollout["frames"].append(np.asarray(observation["pixels"]["top"], dtype=np.uint8))
        self.rollout["state"].append(np.asarray(observation["agent_pos"], dtype=np.float32))
        self.rollout["objects"].append(np.asarray(observation["objects"], dtype=np.float32))
        self.rollout["sentences"].append(sentence)

    def _write_rollout(self) -> None:
        """Frame t's observation with the action chosen from it (the final observation has none)."""
        steps = len(self.rollout["actions"])
        arrays = {key: np.stack(self.rollout[key][:steps]) for key in ("frames", "state", "objects")}
        arrays |= {"actions": np.stack(self.rollout["actions"]), "success": np.array(self.rollout["success"]),
                   "sentences": np.array(self.rollout["sentences"][:steps], dtype=np.str_),
                   "meta": np.array(json.dumps({k: self.current[k] for k in ("seed", "task", "protocol", "spec")}))}
        folder = self.dir / "rollouts"
        folder.mkdir(exist_ok=True)
        final = folder / f"rollout-{self.current['seed']}.npz"
        partial = folder / f".rollout-{self.current['seed']}.{os.getpid()}.npz"
        np.savez_compressed(partial, **arrays)
        partial.replace(final)
        self.rollouts_left -= 1

    def interjection(self, frame: int, sentence: str, spec: dict) -> None:
        if self.current is not None:
            self.current["interjections"].append({"frame": int(frame), "text": sentence, "spec": spec})

    def flush(self) -> None:
        if self.current is not None and self.current["joints"]:
            episode = self.current | {"success": any(self.current["successes"]), "length": len(self.current["joints"])}
            with open(self.path, "a") as f:
                f.write(json.dumps(episode) + "\n")
            if self.rollout is not None and self.rollout["actions"]:
                self._write_rollout()
        self.current = None
        self.rollout = None


def read_episodes(record_dir: str | os.PathLike) -> list[dict]:
    """All recorded episodes under ``record_dir``, sorted by seed."""
    rows = []
    for path in sorted(Path(record_dir).glob("episodes-*.jsonl")):
        rows += [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return sorted(rows, key=lambda r: r["seed"])

