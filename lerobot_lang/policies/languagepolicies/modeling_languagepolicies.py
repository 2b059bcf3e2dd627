"""LanguagePolicies (Stepputtis et al., NeurIPS 2020), a PyTorch port of ``ir-lab/LanguagePolicies``.

As shipped (seed-systems-facts §1.2-1.5, §1.11):

* language: word embeddings -> GRU(32), padded and unknown tokens masked (``text_encoding``);
* top-down attention over the detection rows, ``c = sum_k alpha_k f_k``, and the 44-d context
  ``[c ; l ; start state]``;
* a duration head ``dt`` (with LP's only dropout layer);
* a feedback controller: GRUCell(32) on the robot state, then per step 7x11 basis weights and a
  phase ``phi``; the action ``W psi(phi)`` over 11 *unnormalised* Gaussians is the next state.

Training is free-running (the cell's own output is its next input) on whole episodes
(``episodes.EpisodeCache``); inference feeds the measured state. LP's ``service.py`` re-runs the
whole history each step, but every input of the GRU chain is a measured state and the only
random layer (dropout) sits in the duration head, so carrying the GRU state from step to step
and drawing fresh MC-dropout samples each step computes exactly what the re-run computes.

``adaptive=True`` is seed 002's adaptive model: perception runs at every step on that step's
detections, and a batch element's sentence is re-encoded when its ``task`` changes.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F  # noqa: N812
from torch import Tensor, nn

from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import OBS_STATE

from .configuration_languagepolicies import OBS_OBJECTS, LanguagePoliciesConfig
from .episodes import EpisodeCache, EpisodeDraw
from .processor_languagepolicies import lp_minmax_stats
from .text_encoding import LanguageEncoder

DT_OFFSET = 0.1  # dmp_dt = hard_sigmoid(.) + 0.1 (facts §1.2 step 4)
PHASE_DT_SCALE = 500.0  # phase bias 1 / (500 dmp_dt): 500, not T (LP's T is 350; facts §1.11)
BASIS_LAST_CENTRE = 1.01  # centres linspace(0, 1.01, n_basis) (facts §1.2 step 5)
DURATION_UNITS = (42, 64)
WEIGHT_UNITS = 77
PHASE_UNITS = 16


def hard_sigmoid(x: Tensor) -> Tensor:
    """Keras-2 ``hard_sigmoid``: clip(0.2 x + 0.5, 0, 1).

    LP pins keras 2.12; torch's ``Hardsigmoid`` (and Keras 3) is relu6(x + 3) / 6, slope 1/6, a
    different function (facts §1.2).
    """
    return torch.clamp(0.2 * x + 0.5, 0.0, 1.0)


def gaussian_basis(phase: Tensor, centres: Tensor, variance: float) -> Tensor:
    """LP's basis model: ``psi_i = exp(-(phase - c_i)^2 / (2 variance))``, (..., 1) -> (..., n).

    Not normalised by sum(psi) (facts §1.2): the weights carry the trajectory's scale.
    """
    return torch.exp(-((phase - centres) ** 2) / (2.0 * variance))


class TopDownAttention(nn.Module):
    """``a_k = w_t . (tanh(W1 x_k) * sigmoid(W2 x_k))`` on ``x_k = [l ; f_k]``; returns the logits a_k."""

    def __init__(self, language_dim: int, row_dim: int, units: int):
        super().__init__()
        self.w1 = nn.Linear(language_dim + row_dim, units)
        self.w2 = nn.Linear(language_dim + row_dim, units)
        self.w_t = nn.Linear(units, 1, bias=False)

    def forward(self, language: Tensor, rows: Tensor) -> Tensor:
        """language (..., L), rows (..., N, 5) -> logits (..., N)."""
        x = torch.cat([language.unsqueeze(-2).expand(*rows.shape[:-1], -1), rows], dim=-1)
        return self.w_t(torch.tanh(self.w1(x)) * torch.sigmoid(self.w2(x))).squeeze(-1)


class DurationHead(nn.Module):
    """Dense(42, relu) -> Dropout -> Dense(64, relu) -> Dense(1, hard_sigmoid) + 0.1: LP's ``dmp_dt``."""

    def __init__(self, context_dim: int, dropout: float):
        super().__init__()
        self.hidden = nn.Linear(context_dim, DURATION_UNITS[0])
        self.middle = nn.Linear(DURATION_UNITS[0], DURATION_UNITS[1])
        self.out = nn.Linear(DURATION_UNITS[1], 1)
        self.dropout = dropout

    def forward(self, context: Tensor, mc_dropout: bool = False) -> Tensor:
        """(..., C) -> (..., 1); ``mc_dropout`` keeps dropout on in eval mode (MC dropout)."""
        h = F.dropout(F.relu(self.hidden(context)), self.dropout, training=self.training or mc_dropout)
        return hard_sigmoid(self.out(F.relu(self.middle(h)))) + DT_OFFSET


class MotorPrimitives(nn.Module):
    """The controller cell's output: basis weights W (D x n), phase phi and action W psi(phi)."""

    def __init__(self, config: LanguagePoliciesConfig):
        super().__init__()
        in_dim = config.context_dim + config.controller_units
        self.state_dim, self.n_basis, self.variance = config.state_dim, config.n_basis, config.basis_variance
        out_dim = self.state_dim * self.n_basis
        self.weights = nn.Sequential(nn.Linear(in_dim, WEIGHT_UNITS), nn.ReLU(), nn.Linear(WEIGHT_UNITS, WEIGHT_UNITS),
                                     nn.ReLU(), nn.Linear(WEIGHT_UNITS, out_dim))
        self.phase = nn.Sequential(nn.Linear(in_dim, PHASE_UNITS), nn.ReLU(), nn.Linear(PHASE_UNITS, 1))
        self.register_buffer("centres", torch.linspace(0.0, BASIS_LAST_CENTRE, self.n_basis), persistent=False)

    def forward(self, context: Tensor, e: Tensor, dt: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """context (B, C), GRU output e (B, H), dt (B, 1) -> action (B, D), phase (B, 1), W (B, D, n)."""
        x = torch.cat([context, e], dim=-1)
        weights = self.weights(x).view(-1, self.state_dim, self.n_basis)
        phase = hard_sigmoid(self.phase(x)) + 1.0 / (PHASE_DT_SCALE * dt)  # not clipped (facts §1.2)
        psi = gaussian_basis(phase, self.centres, self.variance)
        return (weights @ psi.unsqueeze(-1)).squeeze(-1), phase, weights


class LanguagePoliciesModel(nn.Module):
    """LP's network: language, attention, context, duration and the feedback controller."""

    def __init__(self, config: LanguagePoliciesConfig):
        super().__init__()
        self.language = LanguageEncoder(config)
        self.attention = TopDownAttention(config.language_units, 5, config.attention_units)
        self.duration = DurationHead(config.context_dim, config.dropout)
        self.cell = nn.GRUCell(config.state_dim, config.controller_units)
        self.motor = MotorPrimitives(config)
        keras_init(self)

    def encode(self, sentences: list[str]) -> Tensor:
        """(N,) sentences -> (N, language_units)."""
        return self.language(self.language.token_ids(sentences).to(self.cell.weight_ih.device))

    def perceive(self, language: Tensor, objects: Tensor, start: Tensor) -> tuple[Tensor, Tensor]:
        """language (..., L), objects (..., N, 5), start (B, D) -> context (..., 44), attention logits (..., N)."""
        logits = self.attention(language, objects)
        attended = (torch.softmax(logits, dim=-1).unsqueeze(-1) * objects).sum(dim=-2)
        per_step = [1] * (language.dim() - 2)  # (B, D) -> (B, 1, D) for per-step contexts
        start = start.view(start.shape[0], *per_step, start.shape[-1]).expand(*language.shape[:-1], -1)
        return torch.cat([attended, language, start], dim=-1), logits

    def rollout(self, start: Tensor, context: Tensor, dt: Tensor, steps: int) -> tuple[Tensor, Tensor, Tensor]:
        """Free-running controller (LP training): the cell's own output is its next input.

        context / dt are (B, C) / (B, 1), or per step (B, T, C) / (B, T, 1) for the adaptive model.
        Returns actions (B, S, D), phases (B, S) and weights (B, S, D, n) for S = ``steps``.
        """
        h = start.new_zeros(start.shape[0], self.cell.hidden_size)
        previous, actions, phases, weights = start, [], [], []
        per_step = context.dim() == 3
        for t in range(steps):
            h = self.cell(previous, h)
            previous, phase, w = self.motor(context[:, t] if per_step else context, h, dt[:, t] if per_step else dt)
            actions.append(previous)
            phases.append(phase[:, 0])
            weights.append(w)
        return torch.stack(actions, 1), torch.stack(phases, 1), torch.stack(weights, 1)


def keras_init(module: nn.Module) -> None:
    """Keras' default initialisers (facts §1.2): Glorot-uniform kernels, orthogonal recurrent
    kernels, zero biases, embeddings uniform in +-0.05 (torch's defaults differ)."""
    for m in module.modules():
        if isinstance(m, nn.Linear):
            nn.init.xavier_uniform_(m.weight)
            if m.bias is not None:
                nn.init.zeros_(m.bias)
        elif isinstance(m, nn.GRU | nn.GRUCell):
            for name, p in m.named_parameters():
                if name.startswith("weight_ih"):
                    nn.init.xavier_uniform_(p)
                elif name.startswith("weight_hh"):
                    nn.init.orthogonal_(p)
                else:
                    nn.init.zeros_(p)
        elif isinstance(m, nn.Embedding):
            nn.init.uniform_(m.weight, -0.05, 0.05)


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
        self.episodes = self._episode_cache(dataset_stats, dataset_meta)
        self.reset()

    def _episode_cache(self, dataset_stats: dict | None, dataset_meta) -> EpisodeCache | None:
        """Whole episodes of the training dataset (None without ``dataset_meta``: inference only)."""
        if dataset_meta is None:
            return None
        stats = lp_minmax_stats(dataset_stats or dataset_meta.stats, self.config.min_norm_range)
        return EpisodeCache.from_dataset(dataset_meta.root, stats, self.config.max_length,
                                         split_subtasks=self.config.train_on_subtasks)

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
        objects = batch[OBS_OBJECTS].reshape(state.shape[0], -1, 5)  # the batch step leaves 2-D features unbatched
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
        draw = self.episodes.draw(batch["episode_index"], self.config.task_aug_prob if self.training else 0.0,
                                  batch.get("index") if self.config.train_on_subtasks else None)
        losses = self._losses(draw.to(batch["episode_index"].device))
        c = self.config
        weights = {"attention": c.attention_loss_weight, "trajectory": c.trajectory_loss_weight,
                   "phase": c.phase_loss_weight, "weight": c.weight_smoothness_loss_weight, "dt": c.dt_loss_weight}
        total = sum(weights[name] * loss for name, loss in losses.items())
        info = {f"{name}_loss": loss.detach().mean().item() for name, loss in losses.items()}
        return (total if reduction == "none" else total.mean()), info

    def _losses(self, draw: EpisodeDraw) -> dict[str, Tensor]:
        """Per-sample (B,) attention, trajectory, phase, weight-smoothness and duration losses."""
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
        actions, phases, weights = self.model.rollout(draw.start, context, dt, steps)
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


def batch_tasks(batch: dict, batch_size: int) -> list[str]:
    """The batch's sentences (lerobot passes ``task`` as a list of strings)."""
    task = batch.get("task")
    if task is None:
        return [""] * batch_size
    return [task] * batch_size if isinstance(task, str) else list(task)
