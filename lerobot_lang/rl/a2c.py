"""IL + A2C fine-tuning of an ``rvlnbert`` checkpoint in ``lang_tabletop`` with VLN-BERT's shaped reward.

Recurrent VLN-BERT's recipe (seed 004 §3.4, B.4-B.5; seed-systems-facts §5.1, §5.3), scaled down:

* rollouts: the policy's state token is carried through the episode; actions are sampled from
  N(mean action, diag(exp(log_std))) in the normalised joint space (VLN samples its discrete
  choice; a continuous arm needs a Gaussian); the reward is ``ShapedRewardWrapper``'s;
* critic (eq. 5): ``e_t = ReLU(s_t W1) W2`` on the state token, VLN's 768 -> 512 -> 1 scaled to
  d_model -> round(d_model * 512 / 768) -> 1, with VLN's dropout;
* loss per episode: ``-log pi (R - V) + 1/2 (R - V)^2 - 0.01 H``, normalised by its steps, returns
  discounted with gamma = 0.9. Every rollout ends at success or the time limit, where the wrapper
  pays the final reward, so no return is bootstrapped;
* IL: ``il_weight`` (VLN's mlWeight 0.2) times the policy's own training loss on a batch of
  dataset windows, every update.

Writes ``<out>/pretrained_model`` (the fine-tuned policy with its processors), ``<out>/a2c_head.pt``
(critic and log_std), ``<out>/log.jsonl`` (one line per update) and ``<out>/summary.json`` (greedy
success rate and shaped return on ``--eval-episodes`` fixed seeds, before and after). Everything is
written to ``<out>.tmp`` first and renamed at the end.
"""

from __future__ import annotations

import functools
import json
import shutil
from dataclasses import dataclass
from pathlib import Path

from lerobot_lang.errors import InputError
from lerobot_lang.tasks import TASKS

EVAL_SEED_OFFSET = 100_000  # evaluation scenes never coincide with training rollouts


@dataclass
class A2CConfig:
    """What ``lerobot-lang a2c`` fine-tunes, and how (defaults are VLN-BERT's where it has one)."""

    policy: Path
    """rvlnbert checkpoint folder (pretrained_model)."""
    dataset: Path
    """LeRobot dataset root for the IL loss."""
    out: Path
    """Output folder (must not exist unless ``overwrite``)."""
    overwrite: bool = False
    """Replace ``out`` if it exists."""
    task: str = "pick"
    """Env task."""
    updates: int = 20
    """Optimizer updates."""
    episodes_per_update: int = 2
    """Rollouts per update."""
    max_steps: int = 80
    """Time limit of a rollout in steps."""
    eval_episodes: int = 4
    """Greedy episodes before and after (0 skips)."""
    camera_size: tuple[int, int] = (64, 64)
    """HxW of the env camera."""
    lr: float = 1e-5
    """AdamW learning rate (VLN-BERT 1e-5)."""
    gamma: float = 0.9
    """Discount (VLN-BERT 0.9)."""
    entropy_coef: float = 0.01
    """Entropy bonus (VLN-BERT 0.01)."""
    il_weight: float = 0.2
    """Weight of the IL loss (VLN-BERT mlWeight 0.2)."""
    il_batch_size: int = 4
    """Dataset windows per IL loss."""
    init_log_std: float = -2.0
    """Initial log std of the Gaussian actions (normalised units)."""
    seed: int = 0
    """Seed of torch and of the rollout scenes."""


def check_inputs(args: A2CConfig) -> None:
    """Raise :class:`InputError` naming the file or field before anything is written."""
    config = args.policy / "config.json"
    if not config.is_file():
        raise InputError(f"{config} not found: --policy must be a checkpoint folder (.../pretrained_model)")
    kind = json.loads(config.read_text()).get("type")
    if kind != "rvlnbert":
        raise InputError(f"{config}: field 'type' is {kind!r}, expected 'rvlnbert'")
    if not (args.dataset / "meta" / "info.json").is_file():
        raise InputError(f"{args.dataset / 'meta' / 'info.json'} not found: --dataset must be a LeRobot dataset root")
    if args.out.exists() and not args.overwrite:
        raise InputError(f"{args.out} exists (pass --overwrite to replace it)")
    if args.task not in TASKS:
        raise InputError(f"task {args.task!r} is not one of {', '.join(TASKS)}")
    for name in ("updates", "episodes_per_update", "max_steps", "il_batch_size"):
        if getattr(args, name) < 1:
            raise InputError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")


def fine_tune(args: A2CConfig) -> dict:
    """Run the fine-tuning; returns the summary (greedy success and shaped return, before and after)."""
    check_inputs(args)
    import torch
    from tqdm import tqdm

    torch.manual_seed(args.seed)
    trainer = A2CTrainer(args)
    summary = {"before": trainer.evaluate(args.eval_episodes)}
    tmp = args.out.with_name(args.out.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    with (tmp / "log.jsonl").open("w") as log:
        for update in tqdm(range(args.updates), desc="A2C updates"):
            first = args.seed + update * args.episodes_per_update
            row = trainer.update(list(range(first, first + args.episodes_per_update)))
            log.write(json.dumps({"update": update, **row}) + "\n")
    summary["after"] = trainer.evaluate(args.eval_episodes)
    trainer.save(tmp)
    (tmp / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if args.out.exists():
        shutil.rmtree(args.out)
    tmp.rename(args.out)
    return summary


class A2CTrainer:
    """The policy, its processors, the critic, the shaped-reward env and the IL data stream."""

    def __init__(self, args: A2CConfig):
        import torch
        from lerobot.datasets.factory import resolve_delta_timestamps
        from lerobot.datasets.lerobot_dataset import (
            LeRobotDataset,
            LeRobotDatasetMetadata,
        )
        from lerobot.policies import make_pre_post_processors
        from lerobot.utils.collate import lerobot_collate_fn
        from torch import nn

        from lerobot_lang.envs import LangTabletopEnv
        from lerobot_lang.envs.reward_shaping import (
            ShapedRewardWrapper,
            expert_tcp_path,
        )
        from lerobot_lang.policies.rvlnbert import RVLNBertPolicy

        self.args = args
        meta = LeRobotDatasetMetadata("local/a2c", root=args.dataset)
        self.policy = RVLNBertPolicy.from_pretrained(args.policy, dataset_meta=meta)
        cpu = {"device_processor": {"device": "cpu"}}
        self.pre, self.post = make_pre_post_processors(self.policy.config, pretrained_path=str(args.policy),
                                                       preprocessor_overrides=cpu, postprocessor_overrides=cpu)
        d = self.policy.config.d_model
        self.critic = nn.Sequential(nn.Linear(d, round(d * 512 / 768)), nn.ReLU(), nn.Dropout(0.5),
                                    nn.Linear(round(d * 512 / 768), 1))
        self.log_std = nn.Parameter(torch.full((self.policy.config.action_dim,), args.init_log_std))
        params = [*self.policy.parameters(), *self.critic.parameters(), self.log_std]
        self.optimizer = torch.optim.AdamW(params, lr=args.lr)
        dataset = LeRobotDataset("local/a2c", root=args.dataset, video_backend="pyav",
                                 delta_timestamps=resolve_delta_timestamps(self.policy.config, meta))
        self.il_batches = _forever(torch.utils.data.DataLoader(dataset, batch_size=args.il_batch_size, shuffle=True,
                                                                         collate_fn=lerobot_collate_fn))
        reference = functools.lru_cache(maxsize=None)(lambda seed: expert_tcp_path(args.task, seed))
        self.env = ShapedRewardWrapper(LangTabletopEnv(args.task, camera_size=args.camera_size), reference=reference,
                                       max_steps=args.max_steps)

    def _observation(self, obs: dict) -> dict:
        from lerobot.envs.utils import preprocess_observation

        batch = preprocess_observation(obs)
        batch["task"] = self.env.unwrapped.task_description
        return self.pre(batch)

    def rollout(self, seed: int, greedy: bool) -> dict:
        """One episode; sampled actions keep their log-probs, entropies and values for the loss."""
        import torch

        self.policy.reset()
        obs, _ = self.env.reset(seed=seed)
        log_probs, entropies, values, rewards, info = [], [], [], [], {}
        done = False
        while not done:
            out = self.policy.step(self._observation(obs))
            action = out.action
            if not greedy:
                dist = torch.distributions.Normal(out.action, self.log_std.exp())
                action = dist.sample()
                log_probs.append(dist.log_prob(action).sum(-1))
                entropies.append(dist.entropy().sum(-1))
                values.append(self.critic(out.state)[:, 0])
            joints = self.post(action.detach())[0].numpy()
            obs, reward, terminated, truncated, info = self.env.step(joints)
            rewards.append(reward)
            done = terminated or truncated
        return {"log_probs": log_probs, "entropies": entropies, "values": values, "rewards": rewards,
                "success": bool(info.get("is_success", False)), "ndtw": float(info["ndtw"])}

    def episode_loss(self, episode: dict):
        """A2C's loss for one episode, normalised by its steps (facts §5.3)."""
        import torch

        returns, running = [], 0.0
        for reward in reversed(episode["rewards"]):
            running = reward + self.args.gamma * running
            returns.append(running)
        returns = torch.tensor(returns[::-1])
        values = torch.cat(episode["values"])
        advantage = returns - values
        policy_term = -(torch.cat(episode["log_probs"]) * advantage.detach())
        loss = policy_term + 0.5 * advantage**2 - self.args.entropy_coef * torch.cat(episode["entropies"])
        return loss.sum() / len(episode["rewards"])

    def update(self, seeds: list[int]) -> dict:
        """Rollouts on ``seeds``, one IL batch, one optimizer step; returns the logged numbers."""
        import torch

        self.policy.train()
        self.critic.train()
        episodes = [self.rollout(seed, greedy=False) for seed in seeds]
        rl_loss = sum(self.episode_loss(e) for e in episodes) / len(episodes)
        il_loss, _ = self.policy.forward(self.pre(next(self.il_batches)))
        loss = rl_loss + self.args.il_weight * il_loss
        self.optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_([p for group in self.optimizer.param_groups for p in group["params"]], 10.0)
        self.optimizer.step()
        return {"rl_loss": rl_loss.item(), "il_loss": il_loss.item(),
                "return": sum(sum(e["rewards"]) for e in episodes) / len(episodes),
                "success": sum(e["success"] for e in episodes) / len(episodes),
                "steps": sum(len(e["rewards"]) for e in episodes) / len(episodes)}

    def evaluate(self, n_episodes: int) -> dict:
        """Greedy (mean-action) episodes on fixed seeds: success rate, mean shaped return, final nDTW."""
        import torch

        if n_episodes == 0:
            return {}
        self.policy.eval()
        with torch.no_grad():
            episodes = [self.rollout(EVAL_SEED_OFFSET + k, greedy=True) for k in range(n_episodes)]
        return {"episodes": n_episodes, "success_rate": sum(e["success"] for e in episodes) / n_episodes,
                "mean_return": sum(sum(e["rewards"]) for e in episodes) / n_episodes,
                "mean_final_ndtw": sum(e["ndtw"] for e in episodes) / n_episodes,
                "mean_steps": sum(len(e["rewards"]) for e in episodes) / n_episodes}

    def save(self, folder: Path) -> None:
        import torch

        model = folder / "pretrained_model"
        self.policy.save_pretrained(model)
        self.pre.save_pretrained(model)
        self.post.save_pretrained(model)
        torch.save({"critic": self.critic.state_dict(), "log_std": self.log_std.detach()}, folder / "a2c_head.pt")


def _forever(loader):
    while True:
        yield from loader
