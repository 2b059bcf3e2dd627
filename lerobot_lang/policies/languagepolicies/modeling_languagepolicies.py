"""LanguagePolicies (Stepputtis et al., NeurIPS 2020), a PyTorch port of ``ir-lab/LanguagePolicies``.

The network (language, top-down attention, duration head, feedback controller over LP's basis
functions) is :class:`~lerobot_lang.policies.common.lp_network.LanguagePoliciesModel`, shared with
FCVN. Training is free-running (the cell's own output is its next input) on whole episodes
(:class:`~lerobot_lang.policies.common.episodes.EpisodeCache`); inference feeds the measured state.
LP's ``service.py`` re-runs the whole history each step, but every input of the GRU chain is a
measured state and the only random layer (dropout) sits in the duration head, so carrying the GRU
state from step to step and drawing fresh MC-dropout samples each step computes exactly what the
re-run computes.

``adaptive=True`` is seed 002's adaptive model: perception runs at every step on that step's
detections, and a batch element's sentence is re-encoded when its ``task`` changes.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F  # noqa: N812
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import OBS_STATE
from torch import Tensor

from lerobot_lang.policies.common.constants import OBJECT_ROW_DIM, OBS_OBJECTS
from lerobot_lang.policies.common.episodes import (
    EpisodeCache,
    EpisodeDraw,
    episode_cache,
)
from lerobot_lang.policies.common.features import resolve_shared_range
from lerobot_lang.policies.common.lp_network import LanguagePoliciesModel
from lerobot_lang.policies.common.text_encoding import batch_tasks

from .configuration_languagepolicies import LanguagePoliciesConfig


class LanguagePoliciesPolicy(PreTrainedPolicy):
    """LanguagePolicies for lerobot: trained on whole episodes, run one step per ``select_action``.

    Inference state (cleared by :meth:`reset`): the controller's GRU state, the context of the
    first step (one-shot) or of the current step (adaptive), the sentences, the stop latch. Each
    step draws ``mc_samples`` MC-dropout samples in one batch; the action is their mean and
    ``last_confidence`` their std (normalised units), ``last_phase`` their mean phase.
    """

    config_class = LanguagePoliciesConfig
    name = "languagepolicies"

    def __init__(self, config: LanguagePoliciesConfig, dataset_stats: dict | None = None, dataset_meta=None, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.config = config
        self.model = LanguagePoliciesModel(config)
        # whole episodes of the training dataset (None without dataset_meta: inference only)
        self.episodes: EpisodeCache | None = episode_cache(dataset_meta, dataset_stats, config.min_norm_range,
                                                           config.max_length, split_subtasks=config.train_on_subtasks,
                                                           shared_range=resolve_shared_range(config))
        self.reset()

    def get_optim_params(self) -> dict:
        return self.parameters()

    def reset(self):
        """Forget the episode: call at every environment reset."""
        self._h: Tensor | None = None
        self._start: Tensor | None = None
        self._language: Tensor | None = None
        self._context: Tensor | None = None
        self._tasks: list[str] = []
        self._stopped: Tensor | None = None
        self._held: Tensor | None = None
        self.last_confidence: Tensor | None = None
        self.last_phase: Tensor | None = None
        self.last_attention: Tensor | None = None  # (B, N) softmax over the detection rows

    # ------------------------------------------------------------------------------ inference
    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        """One control step: (B, D) normalised next state (the postprocessor unnormalises it)."""
        return self.predict_action_chunk(batch)[:, 0]

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        """One control step as a chunk of one, (B, 1, D); advances the episode state."""
        self.eval()
        state = batch[OBS_STATE]
        objects = batch[OBS_OBJECTS].reshape(state.shape[0], -1, OBJECT_ROW_DIM)  # (B, 30) or one unbatched (30,)
        tasks = batch_tasks(batch, state.shape[0])
        if self._h is None:
            self._begin_episode(state, objects, tasks)
        else:
            if self.config.restart_on_new_command and tasks != self._tasks:
                self._restart_changed(state, objects, tasks)
            if self.config.adaptive:
                self._update_perception(objects, tasks)
        self._h = self.model.cell(state, self._h)
        action, phase, spread = self._mc_step(self._context, self._h)
        action = torch.where(self._stopped[:, None], self._held, action)
        self._stopped = self._stopped | (phase >= self.config.stop_phase)
        self._held, self.last_phase, self.last_confidence = action, phase, spread
        return action[:, None]

    def _begin_episode(self, state: Tensor, objects: Tensor, tasks: list[str]) -> None:
        """LP's reset: encode the sentence and perceive once (one-shot), from the first observation."""
        self._start, self._tasks = state, list(tasks)
        self._language = self.model.encode(self._tasks)
        self._context, logits = self.model.perceive(self._language, objects, state)
        self.last_attention = torch.softmax(logits, dim=-1)
        self._h = state.new_zeros(state.shape[0], self.config.controller_units)
        self._stopped = torch.zeros(state.shape[0], dtype=torch.bool, device=state.device)
        self._held = torch.zeros_like(state)

    def _restart_changed(self, state: Tensor, objects: Tensor, tasks: list[str]) -> None:
        """A new command for some elements: LP's reset for just those, from this step."""
        changed = torch.tensor([old != new for old, new in zip(self._tasks, tasks, strict=True)])
        idx = changed.nonzero().flatten().tolist()
        language = self.model.encode([tasks[i] for i in idx])
        context, logits = self.model.perceive(language, objects[idx], state[idx])
        self._start[idx], self._language[idx], self._context[idx] = state[idx], language, context
        self._h[idx], self._stopped[idx] = 0.0, False
        attention = self.last_attention.clone()
        attention[idx] = torch.softmax(logits, dim=-1)
        self.last_attention, self._tasks = attention, list(tasks)

    def _update_perception(self, objects: Tensor, tasks: list[str]) -> None:
        """Adaptive model: re-encode changed sentences, re-run attention on this step's detections."""
        changed = [i for i, (old, new) in enumerate(zip(self._tasks, tasks, strict=True)) if old != new]
        if changed:
            language = self._language.clone()
            language[changed] = self.model.encode([tasks[i] for i in changed])
            self._language, self._tasks = language, list(tasks)
        self._context, logits = self.model.perceive(self._language, objects, self._start)
        self.last_attention = torch.softmax(logits, dim=-1)

    def _mc_step(self, context: Tensor, h: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """``mc_samples`` MC-dropout samples of one step in one batch: mean action, mean phase, std.

        Row ``k * B + b`` is sample k of element b. Dropout acts in the duration head only, so the
        GRU state is shared and tiled after the cell.
        """
        k, b = self.config.mc_samples, context.shape[0]
        tiled = context.repeat(k, 1)
        dt = self.model.duration(tiled, mc_dropout=True)
        action, phase, _ = self.model.motor(tiled, h.repeat(k, 1), dt)
        action, phase = action.view(k, b, -1), phase.view(k, b)
        return action.mean(0), phase.mean(0), action.std(0, correction=0)

    # ------------------------------------------------------------------------------ training
    def forward(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict]:
        """LP's five losses on the whole episodes of the batch's ``episode_index`` (facts §1.4)."""
        if self.episodes is None:
            raise RuntimeError("LanguagePolicies trains on whole episodes: build the policy with dataset_meta "
                               "(lerobot's make_policy passes it)")
        losses = self._losses(self._draw(batch).to(batch["episode_index"].device))
        c = self.config
        weights = {"attention": c.attention_loss_weight, "trajectory": c.trajectory_loss_weight,
                   "phase": c.phase_loss_weight, "weight": c.weight_smoothness_loss_weight, "dt": c.dt_loss_weight}
        total = sum(weights[name] * loss for name, loss in losses.items())
        info = {f"{name}_loss": loss.detach().mean().item() for name, loss in losses.items()}
        return (total if reduction == "none" else total.mean()), info

    def _draw(self, batch: dict[str, Tensor]) -> EpisodeDraw:
        """The step's trajectories: those of the batch's frames, or ``trajectory_batch_size`` uniform ones."""
        paraphrase_prob = self.config.task_aug_prob if self.training else 0.0
        if self.config.trajectory_sampling == "uniform":
            n = self.config.trajectory_batch_size or len(batch["episode_index"])
            return self.episodes.draw_uniform(n, paraphrase_prob)
        return self.episodes.draw(batch["episode_index"], paraphrase_prob,
                                  batch.get("index") if self.config.train_on_subtasks else None)

    def _losses(self, draw: EpisodeDraw, reference: bool = False) -> dict[str, Tensor]:
        """Per-sample (B,) attention, trajectory, phase, weight-smoothness and duration losses.

        The rollout computes each element's steps up to one past its length (what the losses read,
        :meth:`LanguagePoliciesModel.rollout_active`); ``reference=True`` runs the plain rollout over
        the batch's longest length instead (same losses; kept for tests and the training benchmark).
        """
        t_max = self.config.max_length
        steps = min(t_max, int(draw.length.max()) + 1)  # one past the longest: W_{t+1} of its last step
        mask = draw.mask[:, :steps]
        language = self.model.encode(draw.sentences)[draw.sentence_ids]
        if self.config.adaptive:
            context, logits = self.model.perceive(language[:, :steps], draw.objects[:, :steps], draw.start)
            slots = draw.target_slots[:, :steps]
        else:
            context, logits = self.model.perceive(language[:, 0], draw.objects[:, 0], draw.start)
            slots = draw.target_slots[:, 0]
        dt = self.model.duration(context)
        if reference:
            actions, phases, weights = self.model.rollout(draw.start, context, dt, steps)
        else:
            actions, phases, weights = self.model.rollout_active(draw.start, context, dt,
                                                                 (draw.length + 1).clamp(max=steps))
        dim_weights = actions.new_tensor(self.config.trajectory_dim_weights)
        trajectory = ((draw.targets[:, :steps] - actions) ** 2 * dim_weights).mean(-1)
        smoothness = ((weights[:, 1:] - weights[:, :-1]) ** 2).mean((-1, -2))
        return {
            "attention": self._per_step_mean(-(slots * F.log_softmax(logits, -1)).sum(-1), mask),
            "trajectory": (trajectory * mask).sum(1) / t_max,  # a mean over all T steps (facts §1.4)
            "phase": ((draw.phase[:, :steps] - phases) ** 2 * mask).sum(1) / t_max,
            "weight": (smoothness * mask[:, :-1]).sum(1) / (t_max - 1),
            "dt": self._per_step_mean((dt[..., 0] - self._dt_target(draw.length, dt)) ** 2, mask),
        }

    def _dt_target(self, length: Tensor, dt: Tensor) -> Tensor:
        """LP's duration target length / T, shaped like dt[..., 0] ((B,) or (B, S))."""
        target = length.float() / self.config.max_length
        return target[:, None] if dt.dim() == 3 else target

    def _per_step_mean(self, loss: Tensor, mask: Tensor) -> Tensor:
        """(B,) one-shot losses pass through; (B, S) adaptive ones are averaged over valid steps."""
        if loss.dim() == 1:
            return loss
        return (loss * mask).sum(1) / mask.sum(1).clamp(min=1)


def mc_step_loop(policy: LanguagePoliciesPolicy, context: Tensor, h: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Reference for ``LanguagePoliciesPolicy._mc_step``: one duration-head + motor call per MC sample.

    The naive per-sample loop that the batched pass replaces; tests check they agree for the same
    seed and ``benchmarks/bench_lp_latency.py`` times both.
    """
    samples = []
    for _ in range(policy.config.mc_samples):
        dt = policy.model.duration(context, mc_dropout=True)
        action, phase, _ = policy.model.motor(context, h, dt)
        samples.append((action, phase[:, 0]))
    actions, phases = (torch.stack(x) for x in zip(*samples, strict=True))
    return actions.mean(0), phases.mean(0), actions.std(0, correction=0)
