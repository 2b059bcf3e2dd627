"""How far a policy's closed-loop rollout drifts from the demo it was trained on (issue 15, item 1).

    .venv/bin/python benchmarks/closed_loop_drift.py --root outputs/memorise/data/pick_10 --episodes 0,1,2 \\
        --side 64 CKPT [CKPT ...]

For each chosen demo episode the env replays the demo's own scene (``--env.scene_seeds`` = the
sidecar's expert seed) and lerobot-eval's ``rollout`` runs the checkpoint closed loop, with its
saved pre/post-processors. Printed per checkpoint, beside its teacher-forced next-command error
(``next_command_error.py``, on the dataset's decoded frames) and its teacher-forced error on the env's
own renders (the env stepped with the demo's recorded commands, so it revisits the demo's states; a
gap between the two is the decoded-vs-rendered image gap): the mean distance (rad, over the 6 arm joints) between the rollout's
joints and the demo's at the same step, at steps 5, 10, 20, 30 and 40, the distance
from the demo's path there (to the nearest demo state, so a rollout that lags but follows scores
low), and whether the episode succeeded. A policy whose teacher-forced error is small but whose rollout leaves the demo within a
few steps fails on compounding error (covariate shift), not on fitting.
"""

import argparse
import json

import numpy as np
import torch
from next_command_error import next_command_error

CHECK_STEPS = (5, 10, 20, 30, 40)


def demo_column(root: str, episode: int, key: str) -> np.ndarray:
    """One non-image column of a demo episode, (T, D) float32."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("local/demos", root=root, episodes=[episode], video_backend="pyav")
    return np.stack([np.asarray(v, dtype=np.float32) for v in ds.hf_dataset.with_format(None)[key]])


def make_scene_env(policy_config, scene_seed: int, side: int):
    """(vector env of one, env pre/post-processors) replaying one scene."""
    from lerobot.envs.factory import make_env, make_env_pre_post_processors

    from lerobot_lang.envs.configs import LangTabletopEnvConfig

    env_cfg = LangTabletopEnvConfig(task="pick", observation_height=side, observation_width=side, scene_seeds=[scene_seed])
    env = next(iter(next(iter(make_env(env_cfg, n_envs=1).values())).values()))
    return env, *make_env_pre_post_processors(env_cfg, policy_config)


def rendered_teacher_forced_error(loaded: tuple, root: str, episodes: list[int], side: int) -> float:
    """Mean |policy - demo| next command (6 arm joints, rad) on the env's renders of the demo's states."""
    from lerobot.envs.utils import preprocess_observation

    from lerobot_lang.sidecar import read_episode_entries

    policy, pre, post = loaded
    seeds = [int(e["info"]["expert_seed"]) for e in read_episode_entries(root)]
    errors = []
    for episode in episodes:
        env, env_pre, _ = make_scene_env(policy.config, seeds[episode], side)
        actions = demo_column(root, episode, "action")
        observation, _ = env.reset(seed=[0])
        policy.reset()
        for t in range(len(actions)):
            obs = env_pre(preprocess_observation(observation) | {"task": list(env.call("task_description"))})
            with torch.inference_mode():
                predicted = post(policy.select_action(pre(obs)))[0].numpy()
            errors.append(float(np.abs(predicted - actions[t])[:6].mean()))
            observation, _, terminated, truncated, _ = env.step(actions[t][None])
            if terminated[0] or truncated[0]:  # the demo's last command succeeded; the env resets itself
                break
        env.close()
    return round(float(np.mean(errors)), 4)


def closed_loop_drift(ckpt: str, root: str, episodes: list[int], side: int) -> dict:
    from lerobot.scripts.lerobot_eval import rollout

    from lerobot_lang.sidecar import read_episode_entries
    from lerobot_lang.viz.policy_replay import load_policy

    policy, pre, post = load_policy(ckpt)
    rendered = rendered_teacher_forced_error((policy, pre, post), root, episodes, side)
    seeds = [int(e["info"]["expert_seed"]) for e in read_episode_entries(root)]
    drift = {k: [] for k in CHECK_STEPS}
    off_path = {k: [] for k in CHECK_STEPS}
    successes = []
    for episode in episodes:
        env, env_pre, env_post = make_scene_env(policy.config, seeds[episode], side)
        policy.reset()
        with torch.no_grad():
            out = rollout(env, policy, env_pre, env_post, pre, post, seeds=[0], return_observations=True)
        env.close()
        rolled = out["observation"]["observation.state"][0].numpy()
        demo = demo_column(root, episode, "observation.state")
        for k in CHECK_STEPS:
            if k < min(len(rolled), len(demo)):
                drift[k].append(float(np.abs(rolled[k, :6] - demo[k, :6]).mean()))
            if k < len(rolled):
                off_path[k].append(float(np.abs(demo[:, :6] - rolled[k, :6]).mean(1).min()))
        successes.append(bool(out["success"][0].any()))
    def means(values: dict) -> dict:
        return {k: round(float(np.mean(v)), 4) if v else None for k, v in values.items()}

    return {"rendered_policy_rad": rendered, "drift_rad": means(drift), "off_path_rad": means(off_path),
            "successes": f"{sum(successes)} / {len(successes)}"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoints", nargs="+", help="pretrained_model folders")
    parser.add_argument("--root", required=True, help="the demos the checkpoints were trained on")
    parser.add_argument("--episodes", default="0,1,2", help="comma-separated episode indices")
    parser.add_argument("--side", type=int, default=64, help="camera side the env renders")
    args = parser.parse_args()
    torch.set_num_threads(1)
    episodes = [int(e) for e in args.episodes.split(",")]
    for ckpt in args.checkpoints:
        row = {"checkpoint": ckpt, **next_command_error(ckpt, args.root, episodes),
               **closed_loop_drift(ckpt, args.root, episodes, args.side)}
        print(json.dumps(row))


if __name__ == "__main__":
    main()
