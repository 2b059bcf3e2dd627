"""Where a memorise replay's grasp goes wrong (issue 15, item 1): the close, against the demo's.

    .venv/bin/python benchmarks/grasp_misses.py --root outputs/mem/data/pick_10_png_noise0 CKPT [CKPT ...]

Each demo episode's own scene is replayed closed loop (``closed_loop_drift.py``'s env and lerobot's
``rollout``). Per episode it prints whether the pick succeeded, the step at which the gripper is
first commanded closed (command > 0.5) in the demo and in the rollout, the distance (rad, mean over
the 6 arm joints) between the rollout's joints and the demo's at their own closes, the gap in the
first arm joints' closest approach to the demo's close pose, and how often the rollout's gripper
command crosses 0.5 (1 = one clean close). A miss with a close pose far from the demo's is a
reaching error; one at the demo's pose but early or late is a timing error; several crossings are a
gripper that chatters.
"""

import argparse
import json

import numpy as np
import torch
from closed_loop_drift import demo_column, make_scene_env

CLOSED = 0.5


def first_close(gripper: np.ndarray) -> int | None:
    hits = np.flatnonzero(gripper > CLOSED)
    return int(hits[0]) if len(hits) else None


def grasp_rows(ckpt: str, root: str, side: int) -> list[dict]:
    from lerobot.scripts.lerobot_eval import rollout

    from lerobot_lang.sidecar import read_episode_entries
    from lerobot_lang.viz.policy_replay import load_policy

    policy, pre, post = load_policy(ckpt)
    seeds = [int(e["info"]["expert_seed"]) for e in read_episode_entries(root)]
    rows = []
    for episode, seed in enumerate(seeds):
        env, env_pre, env_post = make_scene_env(policy.config, seed, side)
        policy.reset()
        with torch.no_grad():
            out = rollout(env, policy, env_pre, env_post, pre, post, seeds=[0], return_observations=True)
        env.close()
        states = out["observation"]["observation.state"][0].numpy()
        actions = out["action"][0].numpy()
        demo_states, demo_actions = demo_column(root, episode, "observation.state"), demo_column(root, episode, "action")
        demo_close, close = first_close(demo_actions[:, 6]), first_close(actions[:, 6])
        target = demo_states[demo_close, :6]
        row = {"episode": episode, "success": bool(out["success"][0].any()), "demo_close": demo_close, "close": close,
               "closest_to_demo_close_rad": round(float(np.abs(states[:, :6] - target).mean(1).min()), 4),
               "crossings": int(np.abs(np.diff((actions[:, 6] > CLOSED).astype(int))).sum())}
        if close is not None:
            row["pose_gap_at_close_rad"] = round(float(np.abs(states[close, :6] - target).mean()), 4)
        rows.append(row)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoints", nargs="+", help="pretrained_model folders")
    parser.add_argument("--root", required=True, help="the demos the checkpoints were trained on")
    parser.add_argument("--side", type=int, default=64, help="camera side the env renders")
    args = parser.parse_args()
    torch.set_num_threads(1)
    for ckpt in args.checkpoints:
        rows = grasp_rows(ckpt, args.root, args.side)
        for row in rows:
            print(json.dumps({"checkpoint": ckpt, **row}))
        for group, members in (("hits", [r for r in rows if r["success"]]), ("misses", [r for r in rows if not r["success"]])):
            if members:
                gaps = [r.get("pose_gap_at_close_rad", np.nan) for r in members]
                lags = [r["close"] - r["demo_close"] if r["close"] is not None else np.nan for r in members]
                print(json.dumps({"checkpoint": ckpt, "group": group, "episodes": len(members),
                                  "pose_gap_at_close_rad": round(float(np.nanmean(gaps)), 4),
                                  "close_lag_steps": round(float(np.nanmean(lags)), 2),
                                  "never_closed": sum(r["close"] is None for r in members),
                                  "crossings": round(float(np.mean([r["crossings"] for r in members])), 2)}))


if __name__ == "__main__":
    main()
