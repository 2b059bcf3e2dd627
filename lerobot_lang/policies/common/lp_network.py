"""LanguagePolicies' network (Stepputtis et al., NeurIPS 2020), shared by ``languagepolicies`` and ``fcvn``.

As shipped (seed-systems-facts §1.2-1.5, §1.11):

* language: word embeddings -> GRU(32), padded and unknown tokens masked (:mod:`.text_encoding`);
* top-down attention over the detection rows, ``c = sum_k alpha_k f_k``, and the 44-d context
  ``[c ; l ; start state]`` (``object_encoding="onehot"``, ours: the attention reads each row's class
  id as a one-hot instead of LP's scalar; the context keeps the raw rows);
* a duration head ``dt`` (with LP's only dropout layer);
* a feedback controller: GRUCell(32) on the robot state, then per step 7x11 basis weights and a
  phase ``phi``; the action ``W psi(phi)`` over 11 *unnormalised* Gaussians is the next state.

:class:`LanguagePoliciesModel` reads its sizes from a config: a ``LanguagePoliciesConfig``, or an
:class:`LPNetworkConfig` (FCVN's attention variant, which uses the language encoder and the
attention of the whole network; the class and attribute names fix the checkpoints' weight names).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F  # noqa: N812
from torch import Tensor, nn

from .constants import OBJECT_ROW_DIM
from .text_encoding import LanguageEncoder, check_text_encoder


@dataclass
class LPNetworkConfig:
    """The sizes :class:`LanguagePoliciesModel` reads, with LP's shipped values (``LanguagePoliciesConfig``'s
    defaults, which has the same attributes and documents them)."""

    state_dim: int
    text_encoder: str = "minilm"
    glove_path: str | None = None
    glove_max_words: int = 300_000
    learned_embedding_dim: int = 50
    max_tokens: int = 15
    language_units: int = 32
    attention_units: int = 64
    controller_units: int = 32
    n_basis: int = 11
    basis_variance: float = 0.012
    dropout: float = 0.25
    object_encoding: str = "scalar"

    def __post_init__(self):
        check_text_encoder(self.text_encoder, self.glove_path)
        check_object_encoding(self.object_encoding)

    @property
    def context_dim(self) -> int:
        """[attended detection row ; sentence ; start state]: LP's 44-d ``cfeatures``."""
        return OBJECT_ROW_DIM + self.language_units + self.state_dim


OBJECT_ENCODINGS = ("scalar", "onehot")
N_CLASS_IDS = 24  # detector class ids 0 (none) .. 23 (lerobot_lang.language.catalog)


def check_object_encoding(object_encoding: str) -> None:
    if object_encoding not in OBJECT_ENCODINGS:
        raise ValueError(f"object_encoding must be one of {OBJECT_ENCODINGS}, got {object_encoding!r}")


def attention_rows(objects: Tensor, object_encoding: str) -> Tensor:
    """The detection rows as the attention reads them: LP's raw rows (``scalar``: the class id as one
    number, as LP), or the class id as a one-hot over :data:`N_CLASS_IDS` beside the box (``onehot``)."""
    if object_encoding == "scalar":
        return objects
    ids = objects[..., 0].round().long().clamp(0, N_CLASS_IDS - 1)
    return torch.cat([F.one_hot(ids, N_CLASS_IDS).to(objects.dtype), objects[..., 1:]], dim=-1)


def attention_row_dim(object_encoding: str) -> int:
    return OBJECT_ROW_DIM if object_encoding == "scalar" else N_CLASS_IDS + OBJECT_ROW_DIM - 1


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

    def __init__(self, config: LPNetworkConfig):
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

    def context_terms(self, context: Tensor, dt: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """What :meth:`forward` computes from the context and dt alone, once per rollout instead of per
        step: both first layers' context columns (with their biases) and the phase bias 1/(500 dt)."""
        c = context.shape[-1]
        return (F.linear(context, self.weights[0].weight[:, :c], self.weights[0].bias),
                F.linear(context, self.phase[0].weight[:, :c], self.phase[0].bias), 1.0 / (PHASE_DT_SCALE * dt))

    def step(self, weight_terms: Tensor, phase_terms: Tensor, phase_bias: Tensor, e: Tensor,
             e_columns: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """:meth:`forward` from :meth:`context_terms`; ``e_columns`` is both first layers' GRU-output
        columns stacked, ``(WEIGHT_UNITS + PHASE_UNITS, H)``."""
        projected = F.linear(e, e_columns)
        hidden = F.relu(weight_terms + projected[:, :WEIGHT_UNITS])
        weights = self.weights[4](F.relu(self.weights[2](hidden))).view(-1, self.state_dim, self.n_basis)
        phase = hard_sigmoid(self.phase[2](F.relu(phase_terms + projected[:, WEIGHT_UNITS:]))) + phase_bias
        psi = gaussian_basis(phase, self.centres, self.variance)
        return (weights @ psi.unsqueeze(-1)).squeeze(-1), phase, weights

    def e_columns(self, context_dim: int) -> Tensor:
        """Both first layers' columns that multiply the GRU output, stacked (see :meth:`step`)."""
        return torch.cat([self.weights[0].weight[:, context_dim:], self.phase[0].weight[:, context_dim:]])


class LanguagePoliciesModel(nn.Module):
    """LP's network: language, attention, context, duration and the feedback controller."""

    def __init__(self, config: LPNetworkConfig):
        super().__init__()
        self.language = LanguageEncoder(config)
        self.object_encoding = config.object_encoding
        self.attention = TopDownAttention(config.language_units, attention_row_dim(config.object_encoding),
                                          config.attention_units)
        self.duration = DurationHead(config.context_dim, config.dropout)
        self.cell = nn.GRUCell(config.state_dim, config.controller_units)
        self.motor = MotorPrimitives(config)
        keras_init(self)

    def encode(self, sentences: list[str]) -> Tensor:
        """(N,) sentences -> (N, language_units)."""
        return self.language(self.language.token_ids(sentences).to(self.cell.weight_ih.device))

    def perceive(self, language: Tensor, objects: Tensor, start: Tensor) -> tuple[Tensor, Tensor]:
        """language (..., L), objects (..., N, 5), start (B, D) -> context (..., 44), attention logits (..., N)."""
        logits = self.attention(language, attention_rows(objects, self.object_encoding))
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

    def rollout_active(self, start: Tensor, context: Tensor, dt: Tensor, needed: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """:meth:`rollout` computing only the steps a loss reads: element b's first ``needed[b]`` steps.

        The batch is run sorted by ``needed`` (longest first) so that the elements still running at
        step t are a prefix, sliced from the tensors; the context's share of the controller's first
        layers is computed once (:meth:`MotorPrimitives.context_terms`). Each element's steps compute
        what :meth:`rollout` computes (tests: equal losses); steps past ``needed`` are zeros.
        """
        order = torch.argsort(needed, descending=True, stable=True)
        running = [int(n) for n in (needed[order][None, :] > torch.arange(int(needed.max()))[:, None]).sum(1)]
        per_step = context.dim() == 3
        terms = self.motor.context_terms(context[order], dt[order])
        e_columns = self.motor.e_columns(context.shape[-1])
        h = start.new_zeros(start.shape[0], self.cell.hidden_size)
        previous, actions, phases, weights = start[order], [], [], []
        for t, n in enumerate(running):
            h = self.cell(previous[:n], h[:n])
            step_terms = [x[:n, t] if per_step else x[:n] for x in terms]
            previous, phase, w = self.motor.step(*step_terms, h, e_columns)
            actions.append(previous)
            phases.append(phase[:, 0])
            weights.append(w)
        # Scatter the per-step (n_t, ...) outputs into (B, S, ...) in the input order: one index_copy
        # (whose backward is one gather) rather than a copy per step.
        steps = len(running)
        rows = torch.cat([order[:n] * steps + t for t, n in enumerate(running)])
        return tuple(_scatter_steps(torch.cat(x), rows, start.shape[0], steps) for x in (actions, phases, weights))


def _scatter_steps(flat: Tensor, rows: Tensor, batch: int, steps: int) -> Tensor:
    """(sum n_t, ...) step outputs -> (batch, steps, ...), row ``b * steps + t`` from ``rows``; zeros elsewhere."""
    out = flat.new_zeros(batch * steps, *flat.shape[1:]).index_copy(0, rows, flat)
    return out.view(batch, steps, *flat.shape[1:])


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

