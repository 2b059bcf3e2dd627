"""Teacher-forced next-command error of policy checkpoints on demo episodes, against "repeat the state".

    .venv/bin/python benchmarks/next_command_error.py --root data/pick50_val --episodes 0,1,2 CKPT [CKPT ...]

Each frame of the chosen episodes goes through the checkpoint's saved preprocessor,
``select_action`` (``reset()`` at every episode start, so recurrent state and frame buffers run as
in ``lerobot-eval``) and postprocessor. Prints, per checkpoint, the mean absolute error over the 6
arm joints (rad) between the predicted and the demo's next command, beside the error of simply
repeating the current joints. A policy whose error is not well below the repeat-state error has
not learned the demos' per-step motion, and drifts in closed loop.
"""

import argparse
import json

import numpy as np
import torch
from fcvn_val_loss import load_checkpoint


def next_command_error(ckpt: str, root: str, episodes: list[int]) -> dict:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    policy, pre, post = load_checkpoint(ckpt)
    ds = LeRobotDataset("local/demos", root=root, video_backend="pyav", episodes=episodes)
    errors, hold, current = [], [], None
    for i in range(len(ds)):
        frame = ds[i]
        if frame["episode_index"] != current:
            policy.reset()
            current = frame["episode_index"]
        obs = {k: v[None] for k, v in frame.items() if k.startswith("observation.")} | {"task": [frame["task"]]}
        with torch.no_grad():
            action = post(policy.select_action(pre(obs)))[0].numpy()
        target, state = frame["action"].numpy(), frame["observation.state"].numpy()
        errors.append(np.abs(action - target)[:6].mean())
        hold.append(np.abs(state - target)[:6].mean())
    return {"type": policy.config.type, "frames": len(errors), "policy_rad": round(float(np.mean(errors)), 4),
            "repeat_state_rad": round(float(np.mean(hold)), 4)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoints", nargs="+")
    parser.add_argument("--root", required=True, help="a LeRobot dataset of demos (e.g. a held-out set)")
    parser.add_argument("--episodes", default="0,1,2", help="comma-separated episode indices (default 0,1,2)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    for ckpt in args.checkpoints:
        print(json.dumps({"checkpoint": ckpt, **next_command_error(ckpt, args.root, [int(e) for e in args.episodes.split(",")])}), flush=True)


if __name__ == "__main__":
    main()
