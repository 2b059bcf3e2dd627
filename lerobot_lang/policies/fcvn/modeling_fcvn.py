"""FCVN (Deb, seed 000 §3.2-3.4): ResNet-18 features of frames t-1 and t -> dense stack -> 7 joints.

The mainstream network (§4.4): ResNet-18's 512-d global feature of each frame, [f(t-1) ; f(t)]
(1024-d), dense layers with ReLU. The conditioning vector joins it by concatenation:

* ``language`` (Baseline 1, §3.3, Fig. 8): the averaged word embedding of the sentence (§3.1;
  MiniLM's frozen 384-d token table stands in for GloVe-300) through a dense layer to 64 (§4.4),
  concatenated after Fig. 8's 300-d layer. Fig. 8 declares ``Linear(300*300, 128)`` after that
  concatenation, which cannot take the concatenated width; we read it as 300 + 64.
* ``attention`` (Ours, §3.4, Fig. 7): LanguagePolicies' 44-d context [attended detection row ;
  sentence ; start joints] of the episode's first frame (LP's network from ``common.lp_network``),
  concatenated with the mainstream's 44-d output.

Both figures end ``h_t = linear5(x); output = linear(h_t)``: no ReLU between the last two layers
(kept as written).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F  # noqa: N812
from lerobot.policies.diffusion.modeling_diffusion import SpatialSoftmax
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION, OBS_STATE
from torch import Tensor, nn
from torchvision.models import resnet18

from lerobot_lang.policies.common.chunks import ChunkExecutor
from lerobot_lang.policies.common.constants import OBJECT_ROW_DIM, OBS_OBJECTS
from lerobot_lang.policies.common.episodes import EpisodeCache, first_frame_cache
from lerobot_lang.policies.common.features import resolve_shared_range
from lerobot_lang.policies.common.lp_network import (
    LanguagePoliciesModel,
    LPNetworkConfig,
)
from lerobot_lang.policies.common.text_encoding import (
    PAD_ID,
    FrozenEmbedding,
    MiniLMVocabulary,
    batch_tasks,
    token_ids,
)

from .configuration_fcvn import FCVNConfig

RESNET_FEATURES = 512
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


class ResNetTrunk(nn.Module):
    """torchvision ResNet-18 without its classifier (Fig. 7: ``children()[:-1]``): (N, 3, H, W) in [0, 1] -> (N, 512)."""

    features = RESNET_FEATURES

    def __init__(self, image_size: int):
        super().__init__()
        self.body = _without_classifier(resnet18(weights=None))
        self.image_size = image_size
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

    def load_torchvision_weights(self, path: str) -> None:
        """A torchvision ``resnet18`` state dict, e.g. ImageNet's (its ``fc`` classifier is dropped)."""
        net = resnet18(weights=None)
        net.load_state_dict(torch.load(path, map_location="cpu", weights_only=True))
        self.body.load_state_dict(_without_classifier(net).state_dict())

    def forward(self, images: Tensor) -> Tensor:
        side = self.image_size
        if images.shape[-2:] != (side, side):
            images = F.interpolate(images, size=(side, side), mode="bilinear", align_corners=False)
        return self.body((images - self.mean) / self.std).flatten(1)


SMALL_WIDTHS = (16, 32, 64, 128)


class SmallConvTrunk(nn.Module):
    """The CPU preset's trunk (``backbone="small"``): four 3x3 stride-2 convs (16-32-64-128, BatchNorm,
    ReLU), then the last (128, side/16, side/16) map pooled (``small_pooling``): (N, 3, H, W) in [0, 1]
    -> (N, features), about 1/60 of ResNet-18's multiply-adds at the same input size. Not the paper's:
    a size for training on one CPU core."""

    def __init__(self, image_size: int, pooling: str = "mean"):
        super().__init__()
        layers, channels = [], 3
        for width in SMALL_WIDTHS:
            layers += [nn.Conv2d(channels, width, 3, stride=2, padding=1, bias=False), nn.BatchNorm2d(width), nn.ReLU()]
            channels = width
        self.body = nn.Sequential(*layers)
        side = -(-image_size // 2 ** len(SMALL_WIDTHS))  # each stride-2 conv (padding 1) halves, rounding up
        if pooling == "mean":
            self.pool, self.features = nn.Sequential(nn.AdaptiveAvgPool2d(1), nn.Flatten()), channels
        elif pooling == "spatial_softmax":
            keypoints = channels // 2
            self.pool = nn.Sequential(SpatialSoftmax((channels, side, side), num_kp=keypoints), nn.Flatten())
            self.features = 2 * keypoints
        else:
            self.pool, self.features = nn.Flatten(), channels * side * side
        self.image_size = image_size

    def forward(self, images: Tensor) -> Tensor:
        side = self.image_size
        if images.shape[-2:] != (side, side):
            images = F.interpolate(images, size=(side, side), mode="bilinear", align_corners=False)
        return self.pool(self.body(images * 2 - 1))


def _without_classifier(net: nn.Module) -> nn.Sequential:
    return nn.Sequential(*list(net.children())[:-1])


def dense_stack(widths: list[int], relu_last: bool) -> nn.Sequential:
    """Linear layers ``widths[0] -> widths[1] -> ...``, ReLU after each (after the last if ``relu_last``)."""
    layers: list[nn.Module] = []
    for k, (a, b) in enumerate(zip(widths[:-1], widths[1:], strict=True)):
        layers.append(nn.Linear(a, b))
        if relu_last or k < len(widths) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class AveragedWordEmbedding(nn.Module):
    """Baseline 1's sentence feature (§3.1): the mean of its word embeddings (MiniLM's token table)."""

    def __init__(self, max_tokens: int):
        super().__init__()
        self.vocabulary = MiniLMVocabulary()
        self.embedding = FrozenEmbedding(self.vocabulary.table())
        self.max_tokens = max_tokens

    @property
    def dim(self) -> int:
        return self.embedding.table.shape[1]

    def forward(self, sentences: list[str]) -> Tensor:
        ids = token_ids(self.vocabulary, sentences, self.max_tokens).to(self.embedding.table.device)
        valid = (ids != PAD_ID).unsqueeze(-1).float()
        return (self.embedding(ids) * valid).sum(1) / valid.sum(1).clamp(min=1.0)


def attention_lp_config(config: FCVNConfig) -> LPNetworkConfig:
    """The sizes of the LP network whose language + attention modules FCVN uses (LP's for the rest)."""
    return LPNetworkConfig(
        state_dim=config.input_features[OBS_STATE].shape[0], text_encoder=config.text_encoder,
        max_tokens=config.max_tokens, language_units=config.language_units, attention_units=config.attention_units,
    )


class FCVNModel(nn.Module):
    """Trunk, mainstream dense stack, conditioning branch and head (Fig. 7 / Fig. 8)."""

    def __init__(self, config: FCVNConfig):
        super().__init__()
        self.conditioning = config.conditioning
        self.trunk = (SmallConvTrunk(config.image_size, config.small_pooling) if config.backbone == "small"
                      else ResNetTrunk(config.image_size))
        image = config.image_widths
        self.image_mlp = dense_stack([2 * self.trunk.features, *image], relu_last=True)
        if config.conditioning == "language":
            self.sentence = AveragedWordEmbedding(config.max_tokens)
            self.language_dense = nn.Sequential(nn.Linear(self.sentence.dim, config.language_feature_dim), nn.ReLU())
            condition_dim = config.language_feature_dim
        else:
            # LanguagePolicies' model, of which FCVN uses the language encoder and the attention
            # (``perceive``); its controller layers stay unused.
            self.lp = LanguagePoliciesModel(attention_lp_config(config))
            condition_dim = config.attention_dim
        head = config.head_widths
        state_dim = config.input_features[OBS_STATE].shape[0] if config.state_input else 0
        self.head = dense_stack([image[-1] + condition_dim + state_dim, *head], relu_last=False)  # h_t = linear5(.), no ReLU
        self.out = nn.Linear(head[-1], config.action_dim * config.chunk_size)
        self.chunk_shape = (config.chunk_size, config.action_dim)

    def condition(self, tasks: list[str], objects: Tensor | None, start: Tensor | None) -> tuple[Tensor, Tensor | None]:
        """The per-episode vector: (B, 64) sentence feature, or (B, 44) attention context and its logits (B, N)."""
        if self.conditioning == "language":
            return self.language_dense(self.sentence(tasks)), None
        return self.lp.perceive(self.lp.encode(tasks), objects, start)

    def act(self, previous: Tensor, current: Tensor, condition: Tensor, state: Tensor | None = None) -> Tensor:
        """Trunk features (B, F) of frames t-1 and t plus the conditioning (and the joints q_t with
        ``state_input``) -> (B, chunk, 7) next joints."""
        mainstream = self.image_mlp(torch.cat([previous, current], dim=-1))
        inputs = [mainstream, condition] if state is None else [mainstream, condition, state]
        return self.out(self.head(torch.cat(inputs, dim=-1))).view(-1, *self.chunk_shape)


class FCVNPolicy(PreTrainedPolicy):
    """FCVN for lerobot: frame pairs in training, a kept previous frame at inference.

    Inference state (cleared by :meth:`reset`): the previous frame's ResNet feature, the episode's
    conditioning vector (computed once, on the first frame, §3.3 / §3.4) and, with ``chunk_size`` > 1,
    the commands of the last chunk still to execute (or the temporal ensemble). ``last_attention`` holds the attention's softmax
    over the detection rows for ``conditioning="attention"``.
    """

    config_class = FCVNConfig
    name = "fcvn"

    def __init__(self, config: FCVNConfig, dataset_stats: dict | None = None, dataset_meta=None, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.config = config
        self.model = FCVNModel(config)
        self.register_buffer("residual_mask", torch.tensor(config.residual_mask(config.action_dim)), persistent=False)
        if not config.pretrained_path:  # a restored checkpoint already holds these weights
            self._load_initial_weights()
        self.episodes = self._episode_cache(dataset_stats, dataset_meta)
        self.reset()

    def _load_initial_weights(self) -> None:
        c = self.config
        if c.backbone_weights_path:
            self.model.trunk.load_torchvision_weights(c.backbone_weights_path)
        if c.conditioning == "attention" and c.attention_checkpoint:
            trained = _languagepolicies_class().from_pretrained(c.attention_checkpoint)
            self.model.lp.load_state_dict(trained.model.state_dict())
            self.model.lp.requires_grad_(not c.freeze_attention)

    def _episode_cache(self, dataset_stats: dict | None, dataset_meta) -> EpisodeCache | None:
        """Each training episode's first frame (attention conditioning only; None for inference)."""
        if self.config.conditioning != "attention":
            return None
        return first_frame_cache(dataset_meta, dataset_stats, self.config.min_norm_range,
                                 shared_range=resolve_shared_range(self.config))

    def get_optim_params(self):
        return [p for p in self.parameters() if p.requires_grad]

    def reset(self):
        """Forget the episode: call at every environment reset."""
        self._previous: Tensor | None = None
        self._condition: Tensor | None = None
        c = self.config
        self._executor = ChunkExecutor(c.chunk_size, c.n_action_steps, c.temporal_ensemble_coeff)
        self.last_attention: Tensor | None = None

    # ------------------------------------------------------------------------------ inference
    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        """One control step: (B, 7) normalised next joints (the postprocessor unnormalises them): the
        next command of the current chunk, a new chunk every ``n_action_steps`` steps (every step, averaged
        with the earlier chunks' predictions for it, under ``temporal_ensemble_coeff``)."""
        chunk = self.predict_action_chunk(batch)  # also keeps this frame's feature as the next t-1
        return self._executor.next_command(chunk)

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        """The next ``chunk_size`` commands (B, chunk, 7) from frames (t-1, t); keeps frame t's feature."""
        self.eval()
        image = batch[self.config.camera_key]
        current = self.model.trunk(image)
        if self._condition is None:
            self._condition, logits = self._first_frame_condition(batch, image.shape[0])
            self.last_attention = None if logits is None else torch.softmax(logits, dim=-1)
        previous = current if self._previous is None else self._previous
        self._previous = current
        if not self._executor.needs_chunk:  # mid-chunk: the features are kept, the head is not needed
            return torch.stack(self._executor.queue, dim=1)
        state = batch.get(OBS_STATE)
        return self._command(self.model.act(previous, current, self._condition, self._state_input(state)), state)

    def _state_input(self, state: Tensor | None) -> Tensor | None:
        """q_t for the head with ``state_input``, else None."""
        return state if self.config.state_input else None

    def _command(self, output: Tensor, state: Tensor | None) -> Tensor:
        """The network's (B, chunk, 7) output as commands: itself, or changes from the joints q_t (residual_action)."""
        if not self.config.residual_action:
            return output
        joints = state[..., None, : output.shape[-1]]
        return output + joints * self.residual_mask  # excluded joints (gripper) stay absolute

    def _first_frame_condition(self, batch: dict, batch_size: int) -> tuple[Tensor, Tensor | None]:
        tasks = batch_tasks(batch, batch_size)
        if self.config.conditioning == "language":
            return self.model.condition(tasks, None, None)
        objects = batch[OBS_OBJECTS].reshape(batch_size, -1, OBJECT_ROW_DIM)
        return self.model.condition(tasks, objects, batch[OBS_STATE])

    # ------------------------------------------------------------------------------ training
    def forward(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict]:
        """MSE of the next joints (§4.4) on frame pairs (B, 2, ...), plus LP's attention loss when jointly trained."""
        prediction, attention_loss = self.training_chunk(batch)
        info: dict[str, float] = {}
        if self.config.conditioning == "attention":
            info["attention_loss"] = attention_loss.detach().mean().item()
        mse = self._chunk_mse(prediction, batch)
        info["mse_loss"] = mse.detach().mean().item()
        total = mse + self._attention_weight() * attention_loss
        return (total if reduction == "none" else total.mean()), info

    def training_chunk(self, batch: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
        """Teacher-forced commands (B, chunk, 7) for a training batch of frame pairs, and the attention
        cross-entropy (B,) (zeros for ``conditioning="language"``)."""
        frames = batch[self.config.camera_key]
        b = frames.shape[0]
        features = self.model.trunk(frames.flatten(0, 1)).view(b, 2, -1)
        tasks = batch_tasks(batch, b)
        attention_loss = frames.new_zeros(b)
        if self.config.conditioning == "language":
            condition, _ = self.model.condition(tasks, None, None)
        else:
            condition, attention_loss = self._episode_attention(batch["episode_index"], tasks)
        state = batch.get(OBS_STATE)
        current_state = state[:, -1] if state is not None and state.ndim == 3 else state  # q_t of (t-1, t)
        output = self.model.act(features[:, 0], features[:, 1], condition, self._state_input(current_state))
        return self._command(output, current_state), attention_loss

    def _chunk_mse(self, prediction: Tensor, batch: dict[str, Tensor]) -> Tensor:
        """(B,) squared error per joint, averaged over the chunk's steps inside the episode."""
        target = batch[ACTION].view(prediction.shape)  # (B, 7) or lerobot's window (B, chunk, 7)
        error = ((prediction - target) ** 2).mean(-1)
        pad = batch.get(f"{ACTION}_is_pad")
        valid = torch.ones_like(error) if pad is None or self.config.chunk_size == 1 else (~pad).float()
        return (error * valid).sum(-1) / valid.sum(-1).clamp(min=1.0)

    def _episode_attention(self, episode_index: Tensor, tasks: list[str]) -> tuple[Tensor, Tensor]:
        """Context of each sample's episode at its first frame, and LP's attention cross-entropy (B,)."""
        if self.episodes is None:
            raise RuntimeError("conditioning='attention' trains on each episode's first frame: build the policy "
                               "with dataset_meta (lerobot's make_policy passes it)")
        draw = self.episodes.draw(episode_index.cpu(), paraphrase_prob=0.0).to(episode_index.device)
        context, logits = self.model.condition(tasks, draw.objects[:, 0], draw.start)
        loss = -(draw.target_slots[:, 0] * F.log_softmax(logits, dim=-1)).sum(-1)
        return context, loss

    def _attention_weight(self) -> float:
        frozen = self.config.attention_checkpoint and self.config.freeze_attention
        return 0.0 if frozen else self.config.attention_loss_weight


def _languagepolicies_class() -> type[PreTrainedPolicy]:
    """``LanguagePoliciesPolicy``, found as lerobot finds a ``--policy.path`` (by its registered type)."""
    from lerobot.configs import PreTrainedConfig
    from lerobot.policies.factory import get_policy_class
    from lerobot.utils.import_utils import register_third_party_plugins

    if "languagepolicies" not in PreTrainedConfig.get_known_choices():
        register_third_party_plugins()  # lerobot's plugin discovery registers every policy type of ours
    return get_policy_class("languagepolicies")
