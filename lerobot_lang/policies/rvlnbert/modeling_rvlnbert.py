"""A recurrent VLN-BERT-style manipulation policy (Hong et al., seed 004; seed-systems-facts §5.1).

* t = 0: the instruction (MiniLM's frozen WordPiece embeddings, a learned [CLS] in front) runs once
  through a small transformer; the [CLS] output is the initial state s_0, the language tokens are
  cached for the episode.
* every step: the state input ``LayerNorm(tanh(W [s_{t-1} ; q_t]))`` (facts §5.1, with the joint
  state q_t in place of VLN's heading feature), one token per detection row (class embedding + the
  B.1 box encoding ``p W^p``, ``p = [x_tl, y_tl, x_br, y_br, w h]`` in image-normalised units) and
  a few image patch tokens go through L cross-modal layers: [state ; visual] cross-attend to the
  language (which is not updated), self-attend, FFN.
* decision by attention scores (B.2): the last layer's state->object self-attention scores,
  averaged over heads, are the target-selection logits (trained against the target's row, as LP's
  attention loss);
* state update (facts §5.1): ``s_t = LayerNorm(W [x_state ; LayerNorm(att_lang * att_vis)])``,
  ``att_lang`` / ``att_vis`` the input language / visual tokens weighted by the softmax of the
  state's cross / self attention scores;
* the continuous action (7 next joints) is an MLP on s_t (facts §5.1: attention-score logits only
  suit discrete choices).

Without detections (a LeRobot dataset that has none: ``config.uses_detections`` is False) the
visual tokens are the image patches alone, and the target-selection loss is off (no rows to
select from; ``last_target_probs`` stays None).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple

import torch
import torch.nn.functional as F  # noqa: N812
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION, OBS_STATE
from torch import Tensor, nn

from lerobot_lang.policies.common.chunks import ChunkExecutor
from lerobot_lang.policies.common.constants import (
    N_CLASS_IDS,
    OBJECT_ROW_DIM,
    OBS_OBJECTS,
)
from lerobot_lang.policies.common.episodes import first_frame_cache
from lerobot_lang.policies.common.features import resolve_shared_range
from lerobot_lang.policies.common.text_encoding import (
    PAD_ID,
    FrozenEmbedding,
    MiniLMVocabulary,
    batch_tasks,
    token_ids,
)

from .configuration_rvlnbert import RVLNBertConfig

MASKED = -1e9  # score of a padded token (finite, so a fully masked row stays a number)


class ScoredAttention(nn.Module):
    """Multi-head attention that also returns its head-averaged, pre-softmax scores (B, Q, K)."""

    def __init__(self, d_model: int, n_heads: int, dropout: float):
        super().__init__()
        self.n_heads, self.head_dim = n_heads, d_model // n_heads
        self.query, self.key, self.value, self.out = (nn.Linear(d_model, d_model) for _ in range(4))
        self.dropout = nn.Dropout(dropout)

    def _heads(self, x: Tensor) -> Tensor:
        return x.view(x.shape[0], x.shape[1], self.n_heads, self.head_dim).transpose(1, 2)

    def forward(self, x: Tensor, memory: Tensor, memory_valid: Tensor) -> tuple[Tensor, Tensor]:
        q, k, v = self._heads(self.query(x)), self._heads(self.key(memory)), self._heads(self.value(memory))
        scores = (q @ k.transpose(-1, -2)) / math.sqrt(self.head_dim)
        scores = scores.masked_fill(~memory_valid[:, None, None, :], MASKED)
        mixed = self.dropout(torch.softmax(scores, dim=-1)) @ v
        return self.out(mixed.transpose(1, 2).flatten(2)), scores.mean(1)


class CrossModalLayer(nn.Module):
    """VLN-BERT's cross-modal layer: cross-attend to the language, self-attend, FFN (post-LN, as BERT)."""

    def __init__(self, config: RVLNBertConfig):
        super().__init__()
        d = config.d_model
        self.cross = ScoredAttention(d, config.n_heads, config.dropout)
        self.self_attention = ScoredAttention(d, config.n_heads, config.dropout)
        self.ffn = nn.Sequential(nn.Linear(d, config.ffn_dim), nn.GELU(), nn.Linear(config.ffn_dim, d))
        self.norms = nn.ModuleList(nn.LayerNorm(d) for _ in range(3))
        self.dropout = nn.Dropout(config.dropout)

    def forward(self, x: Tensor, x_valid: Tensor, language: Tensor, language_valid: Tensor):
        """x (B, 1 + V, d) -> x, state->language scores (B, Lt), state->visual scores (B, V)."""
        attended, language_scores = self.cross(x, language, language_valid)
        x = self.norms[0](x + self.dropout(attended))
        attended, self_scores = self.self_attention(x, x, x_valid)
        x = self.norms[1](x + self.dropout(attended))
        x = self.norms[2](x + self.dropout(self.ffn(x)))
        return x, language_scores[:, 0], self_scores[:, 0, 1:]


@dataclass
class Language:
    """The cached instruction: tokens (B, 1 + T, d) with [CLS] first, their validity (B, 1 + T)."""

    tokens: Tensor
    valid: Tensor

    @property
    def cls(self) -> Tensor:
        return self.tokens[:, 0]


class InstructionEncoder(nn.Module):
    """[CLS] + MiniLM token embeddings (frozen, projected to d) + positions -> a small transformer."""

    def __init__(self, config: RVLNBertConfig):
        super().__init__()
        self.vocabulary = MiniLMVocabulary()
        self.embedding = FrozenEmbedding(self.vocabulary.table())
        self.max_tokens = config.max_tokens
        d = config.d_model
        self.project = nn.Linear(self.embedding.table.shape[1], d)
        self.cls = nn.Parameter(torch.randn(1, 1, d) * 0.02)
        self.position = nn.Embedding(config.max_tokens + 1, d)
        self.norm = nn.LayerNorm(d)
        layer = nn.TransformerEncoderLayer(d, config.n_heads, config.ffn_dim, config.dropout, activation="gelu",
                                           batch_first=True)
        self.transformer = nn.TransformerEncoder(layer, config.n_language_layers, enable_nested_tensor=False)

    def token_ids(self, sentences: list[str]) -> Tensor:
        return token_ids(self.vocabulary, sentences, self.max_tokens).to(self.embedding.table.device)

    def forward(self, sentences: list[str]) -> Language:
        ids = self.token_ids(sentences)
        words = self.project(self.embedding(ids))
        tokens = torch.cat([self.cls.expand(len(sentences), -1, -1), words], dim=1)
        tokens = self.norm(tokens + self.position.weight[None, : tokens.shape[1]])
        valid = torch.cat([torch.ones_like(ids[:, :1], dtype=torch.bool), ids != PAD_ID], dim=1)
        return Language(self.transformer(tokens, src_key_padding_mask=~valid), valid)


def box_encoding(rows: Tensor) -> Tensor:
    """B.1's 5-d position ``[x_tl/W, y_tl/H, x_br/W, y_br/H, wh/(WH)]`` from ``[cls, ymin, xmin, ymax, xmax]``
    rows whose boxes are already image-normalised (..., 5) -> (..., 5)."""
    ymin, xmin, ymax, xmax = rows[..., 1:5].unbind(-1)
    return torch.stack([xmin, ymin, xmax, ymax, (xmax - xmin) * (ymax - ymin)], dim=-1)


class ObjectTokens(nn.Module):
    """One token per detection row: class embedding + ``p W^p`` (B.1), LayerNorm; all-zero rows are padding."""

    def __init__(self, d_model: int):
        super().__init__()
        self.classes = nn.Embedding(N_CLASS_IDS, d_model)
        self.position = nn.Linear(5, d_model)  # W^p
        self.norm = nn.LayerNorm(d_model)

    def forward(self, rows: Tensor) -> tuple[Tensor, Tensor]:
        classes = rows[..., 0].round().long().clamp(0, N_CLASS_IDS - 1)
        tokens = self.norm(self.classes(classes) + self.position(box_encoding(rows)))
        return tokens, rows.abs().sum(-1) > 0


class PatchTokens(nn.Module):
    """A small conv net pooled to a ``grid x grid`` map: grid**2 patch tokens plus learned positions."""

    def __init__(self, d_model: int, grid: int, image_size: int):
        super().__init__()
        self.image_size = image_size
        self.conv = nn.Sequential(nn.Conv2d(3, 16, 5, stride=2, padding=2), nn.ReLU(),
                                  nn.Conv2d(16, 32, 3, stride=2, padding=1), nn.ReLU(),
                                  nn.AdaptiveAvgPool2d(grid))
        self.project = nn.Linear(32, d_model)
        self.position = nn.Parameter(torch.zeros(1, grid * grid, d_model))
        self.norm = nn.LayerNorm(d_model)

    def forward(self, images: Tensor) -> Tensor:
        side = self.image_size
        if images.shape[-2:] != (side, side):
            images = F.interpolate(images, size=(side, side), mode="bilinear", align_corners=False)
        patches = self.conv(images).flatten(2).transpose(1, 2)
        return self.norm(self.project(patches) + self.position)


class Observation(NamedTuple):
    """One step's inputs to :meth:`RVLNBertModel.step`."""

    joints: Tensor  # (B, D)
    objects: Tensor | None  # (B, N, 5)
    image: Tensor | None  # (B, 3, H, W)


@dataclass
class StepOutput:
    state: Tensor  # (B, d) s_t
    action: Tensor  # (B, action_dim) normalised next joints (the chunk's first)
    chunk: Tensor  # (B, chunk_size, action_dim) the next chunk_size commands
    target_logits: Tensor  # (B, N) state->object attention scores (MASKED for empty rows)
    object_valid: Tensor  # (B, N)


class RVLNBertModel(nn.Module):
    """Instruction encoder, per-step token embedders, L cross-modal layers, state update and heads."""

    def __init__(self, config: RVLNBertConfig):
        super().__init__()
        d = config.d_model
        self.language = InstructionEncoder(config)
        self.state_input = nn.Linear(d + config.state_dim, d)
        self.state_input_norm = nn.LayerNorm(d)
        self.objects = ObjectTokens(d) if config.uses_detections else None
        self.patches = PatchTokens(d, config.patch_grid, config.image_size) if config.camera_key else None
        self.layers = nn.ModuleList(CrossModalLayer(config) for _ in range(config.n_layers))
        self.match_norm = nn.LayerNorm(d)
        self.state_update = nn.Linear(2 * d, d)
        self.state_norm = nn.LayerNorm(d)
        self.action_head = nn.Sequential(nn.Linear(d, d), nn.GELU(), nn.Linear(d, config.action_dim * config.chunk_size))
        self.chunk_shape = (config.chunk_size, config.action_dim)
        self.residual_action = bool(config.residual_action)
        self.register_buffer("residual_mask", torch.tensor(config.residual_mask(config.action_dim)), persistent=False)

    def encode(self, sentences: list[str]) -> Language:
        return self.language(sentences)

    def step(self, state: Tensor, language: Language, joints: Tensor, objects: Tensor | None,
             image: Tensor | None) -> StepOutput:
        """One time step from s_{t-1} (B, d): joints (B, D), objects (B, N, 5) or None (patch tokens
        alone), image (B, 3, H, W) or None."""
        state_in = self.state_input_norm(torch.tanh(self.state_input(torch.cat([state, joints], dim=-1))))
        if objects is not None:
            visual, object_valid = self.objects(objects)
        else:
            visual = state_in.new_zeros(state_in.shape[0], 0, state_in.shape[1])
            object_valid = torch.zeros(state_in.shape[0], 0, dtype=torch.bool, device=state_in.device)
        visual_valid = object_valid
        if self.patches is not None:
            patches = self.patches(image)
            visual = torch.cat([visual, patches], dim=1)
            visual_valid = torch.cat([object_valid, torch.ones(patches.shape[:2], dtype=torch.bool,
                                                               device=patches.device)], dim=1)
        x = torch.cat([state_in[:, None], visual], dim=1)
        x_valid = torch.cat([torch.ones_like(visual_valid[:, :1]), visual_valid], dim=1)
        for layer in self.layers:
            x, language_scores, visual_scores = layer(x, x_valid, language.tokens, language.valid)
        att_language = (torch.softmax(language_scores, -1)[..., None] * language.tokens).sum(1)
        att_visual = (torch.softmax(visual_scores, -1)[..., None] * visual).sum(1)
        matched = self.match_norm(att_language * att_visual)
        new_state = self.state_norm(self.state_update(torch.cat([x[:, 0], matched], dim=-1)))
        n_objects = 0 if objects is None else objects.shape[1]
        chunk = self.action_head(new_state).view(-1, *self.chunk_shape)
        if self.residual_action:  # changes from the current joints (config.residual_action)
            chunk = chunk + joints[:, None, : chunk.shape[-1]] * self.residual_mask  # excluded joints stay absolute
        return StepOutput(new_state, chunk[:, 0], chunk, visual_scores[:, :n_objects], object_valid)


def resolve_residual_action(config: RVLNBertConfig) -> None:
    """Decide ``config.residual_action`` when it is None: True exactly when state and action share one
    range and the state holds the action's joints (state + change is then the next command)."""
    shared = resolve_shared_range(config)
    fits = config.state_dim >= config.action_dim
    if config.residual_action is None:
        config.residual_action = shared and fits
    elif config.residual_action and not (shared and fits):
        raise ValueError("residual_action=true adds the predicted change to the normalised joints: it needs "
                         "observation.state to hold the action's joints with one shared min-max range; set "
                         "--policy.residual_action=false")


def chunk_mse(prediction: Tensor, target: Tensor, pad: Tensor) -> Tensor:
    """(B,) squared error per joint of a (B, chunk, A) prediction, averaged over its steps inside the episode."""
    valid = (~pad).float()
    return (((prediction - target) ** 2).mean(-1) * valid).sum(-1) / valid.sum(-1).clamp(min=1.0)


def target_loss(logits: Tensor, valid: Tensor, slots: Tensor) -> Tensor:
    """LP-style cross-entropy of the target-selection logits (B, N) against the target slot(s) (B, N)."""
    log_probs = F.log_softmax(logits, dim=-1).masked_fill(~valid, 0.0)
    return -(slots * log_probs).sum(-1)


class RVLNBertPolicy(PreTrainedPolicy):
    """The recurrent state-token policy for lerobot (windows in training, a carried state at inference).

    Inference state (cleared by :meth:`reset`): the cached instruction and the state token s_t.
    ``last_target_probs`` is the softmax of the last step's target-selection logits (B, N).
    """

    config_class = RVLNBertConfig
    name = "rvlnbert"

    def __init__(self, config: RVLNBertConfig, dataset_stats: dict | None = None, dataset_meta=None, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.config = config
        resolve_residual_action(config)
        self.model = RVLNBertModel(config)
        # each training episode's first frame, for its target row (None for inference or without detections)
        self.episodes = None
        if config.uses_detections:
            self.episodes = first_frame_cache(dataset_meta, dataset_stats, config.min_norm_range,
                                              shared_range=resolve_shared_range(config))
        self.reset()


    def get_optim_params(self):
        return self.parameters()

    def reset(self):
        """Forget the episode: call at every environment reset."""
        self._language: Language | None = None
        self._tasks: list[str] | None = None
        self._state: Tensor | None = None
        self._window: deque[Observation] = deque(maxlen=self.config.n_steps)
        self._executor = self._new_executor()
        self.last_target_probs: Tensor | None = None

    def _new_executor(self) -> ChunkExecutor:
        c = self.config
        return ChunkExecutor(c.chunk_size, c.n_action_steps, c.temporal_ensemble_coeff)

    # ------------------------------------------------------------------------------ inference
    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        """One control step: (B, 7) normalised next joints; carries the state token to the next call. The
        recurrence reads every observation; with ``chunk_size`` > 1 the command is the current chunk's
        next one, a new chunk every ``n_action_steps`` steps (or ACT's temporal ensemble of them)."""
        return self._executor.next_command(self.predict_action_chunk(batch))

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        """(B, chunk_size, 7): the next commands after this observation (which advances the state)."""
        self.eval()
        out = self.step(batch) if self.config.inference_memory == "carry" else self.window_step(batch)
        return out.chunk

    def step(self, batch: dict[str, Tensor]) -> StepOutput:
        """Advance the carried state by one observation (with gradients unless called under no_grad)."""
        observation = self._observation(batch)
        if self._state is None:
            self._state = self._language.cls
        out = self.model.step(self._state, self._language, *observation)
        self._state = out.state
        return self._record_target(out)

    def window_step(self, batch: dict[str, Tensor]) -> StepOutput:
        """One observation more in the window of the last ``n_steps``, rerun from [CLS] (``inference_memory=window``)."""
        self._window.append(self._observation(batch))
        state = self._language.cls
        for observation in self._window:
            out = self.model.step(state, self._language, *observation)
            state = out.state
        self._state = out.state  # s_t, as carrying would have it while t < n_steps
        return self._record_target(out)

    def _restart_changed(self, tasks: list[str]) -> None:
        """A new instruction for some elements: encode it, and their state token starts over from its [CLS]
        (a window reruns from it anyway); the queued commands of the old instruction are dropped."""
        changed = torch.tensor([old != new for old, new in zip(self._tasks, tasks, strict=True)])
        self._language, self._tasks = self.model.encode(tasks), tasks
        if self._state is not None:
            self._state = torch.where(changed[:, None].to(self._state.device), self._language.cls, self._state)
        self._executor = self._new_executor()

    def _observation(self, batch: dict[str, Tensor]) -> Observation:
        """This step's (joints, objects or None, image or None); encodes the instruction at the episode's start."""
        joints = batch[OBS_STATE]
        tasks = batch_tasks(batch, joints.shape[0])
        if self._language is None:
            self._language, self._tasks = self.model.encode(tasks), tasks
        elif self.config.restart_on_new_command and tasks != self._tasks:
            self._restart_changed(tasks)
        objects = None
        if self.config.uses_detections:
            objects = batch[OBS_OBJECTS].reshape(joints.shape[0], -1, OBJECT_ROW_DIM)
        image = batch[self.config.camera_key] if self.config.camera_key else None
        return Observation(joints, objects, image)

    def _record_target(self, out: StepOutput) -> StepOutput:
        self.last_target_probs = torch.softmax(out.target_logits, dim=-1) if self.config.uses_detections else None
        return out

    # ------------------------------------------------------------------------------ training
    def forward(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict]:
        """Truncated BPTT over the (B, n_steps, ...) window: action MSE + target-selection cross-entropy."""
        joints, actions = batch[OBS_STATE], batch[ACTION]
        b, n = joints.shape[:2]
        pad = batch.get(f"{OBS_STATE}_is_pad", torch.zeros(b, n, dtype=torch.bool, device=joints.device))
        chunk = self.config.chunk_size
        action_pad = batch.get(f"{ACTION}_is_pad", torch.zeros(actions.shape[:2], dtype=torch.bool, device=joints.device))
        language = self.model.encode(batch_tasks(batch, b))
        detections = self.config.uses_detections
        slots = self._target_slots(batch) if detections else None
        camera = self.config.camera_key
        state = language.cls
        mse, ce = joints.new_zeros(b), joints.new_zeros(b)
        for k in range(n):
            image = batch[camera][:, k] if camera else None
            objects = batch[OBS_OBJECTS][:, k].reshape(b, -1, OBJECT_ROW_DIM) if detections else None
            out = self.model.step(state, language, joints[:, k], objects, image)
            real = (~pad[:, k]).float()
            state = torch.where(pad[:, k, None], language.cls, out.state)  # the episode starts after the padding
            mse = mse + real * chunk_mse(out.chunk, actions[:, k : k + chunk], action_pad[:, k : k + chunk])
            if detections:
                ce = ce + real * target_loss(out.target_logits, out.object_valid, slots)
        steps = (~pad).sum(1).clamp(min=1)
        mse, ce = mse / steps, ce / steps
        total = mse + self.config.target_loss_weight * ce
        info = {"mse_loss": mse.detach().mean().item()}
        if detections:
            info["target_loss"] = ce.detach().mean().item()
        return (total if reduction == "none" else total.mean()), info

    def _target_slots(self, batch: dict[str, Tensor]) -> Tensor:
        """(B, N) 1 on the rows of the target object at each sample's frame (LP's rule: its class id; rows
        are per object): after a counter-order, the interjection's target, as the frame's ``task`` says."""
        if self.episodes is None:
            raise RuntimeError("rvlnbert's target loss reads each episode's target: build the policy with "
                               "dataset_meta (lerobot's make_policy passes it)")
        slots = self.episodes.target_slots_at(batch["episode_index"].reshape(-1).cpu(), batch["index"].reshape(-1).cpu())
        return slots.to(batch[OBS_STATE].device)
