"""Configuration of FCVN (``--policy.type=fcvn``): Deb's frame-difference visual controller.

T. Deb, "An Approach to Design Language-Conditioned Low-Level Visual Controller" (seed 000):
§3.2 FCVN, §3.3 Baseline 1 (language only), §3.4 "Ours" (language-conditioned attention),
Fig. 7 / Fig. 8 and §4.4 for the layer sizes. No public code exists (seed-systems-facts §6): this
is the design as the seed text describes it, not verified against the authors' code.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig
from lerobot.utils.constants import OBS_STATE

from lerobot_lang.policies.common.constants import (
    OBJECT_ROW_DIM,
    OBS_OBJECTS,
    objects_shape_problem,
)
from lerobot_lang.policies.common.features import (
    ActionChunkFields,
    ResidualActionFields,
    missing_detections_message,
    pick_camera,
    resolve_shared_range,
)
from lerobot_lang.policies.common.optimizers import FusedAdamConfig
from lerobot_lang.policies.common.processor_minmax import minmax_normalization_mapping

CONDITIONINGS = ("language", "attention")
BACKBONES = ("resnet18", "small")
SMALL_POOLINGS = ("mean", "spatial_softmax", "flatten")
# Fig. 7 (attention): 1024 -> 512 -> 256 -> 128 -> 44, [. ; att 44] -> 32 -> 7.
PAPER_ATTENTION_IMAGE_DIMS = (512, 256, 128, 44)
PAPER_ATTENTION_HEAD_DIMS = (32,)
# Fig. 8 (Baseline 1): 1024 -> 512 -> 300, [. ; language 64] -> 128 -> 64 -> 32 -> 7.
PAPER_LANGUAGE_IMAGE_DIMS = (512, 300)
PAPER_LANGUAGE_HEAD_DIMS = (128, 64, 32)


@PreTrainedConfig.register_subclass("fcvn")
@dataclass
class FCVNConfig(ActionChunkFields, ResidualActionFields, PreTrainedConfig):
    """FCVN: ResNet-18 features of frames t-1 and t, a dense stack, a sentence or attention feature, 7 joints.

    Inputs: one camera (``image_key``) at frames t-1 and t, the batch's ``task`` sentence and, for
    ``conditioning="attention"``, ``observation.state`` and ``observation.objects`` of the episode's
    first frame. Output: the next normalised joint state (the dataset's ``action``), MSE loss (§4.4).

    Frames t-1 and t come from lerobot's ``observation_delta_indices = [-1, 0]`` in training (at an
    episode's first frame lerobot repeats frame 0 as t-1); at inference the policy keeps the previous
    frame's ResNet feature itself (the first step pairs frame 0 with itself, as in training) and
    ``reset()`` forgets it.

    Image size: §4.4 resizes to 224x224. The default here is 128x128 so that one ResNet-18 pass fits
    a 20 Hz loop on one CPU core (``benchmarks/bench_fcvn_rvlnbert_latency.py``); set
    ``image_size=224`` for the paper's input.
    """

    n_obs_steps: int = 1
    """lerobot's field; frames t-1 / t come from ``observation_delta_indices`` instead."""
    normalization_mapping: dict[str, NormalizationMode] = field(default_factory=minmax_normalization_mapping)
    """State and action get LP's widened min-max range (``common.processor_minmax``: one shared range
    when they name the same joints); images keep [0, 1] and get ImageNet's mean/std inside the model;
    detection rows stay raw."""
    shared_state_action_range: bool | None = None
    """One min-max range for state and action (LP's rule) or one each. None: decided when the policy
    is built from a dataset, True when ``observation.state`` and ``action`` name the same joints in
    the same order (the dataset's feature names), and saved in config.json."""

    residual_action: bool = False
    """Our addition (not Deb's): the network predicts the next command's change from the current
    normalised joints ``observation.state`` (action = q_t + output) instead of the command itself, so
    the joints need not be read off the pixels exactly. Needs the state to hold the action's joints
    with one shared min-max range (lang_tabletop's do). The CPU preset turns it on."""

    state_input: bool = False
    """Our addition (not Deb's, whose network sees only pixels; ACT and Diffusion Policy also read the
    joints): the normalised joints q_t join the mainstream feature before the head, so where the arm is
    comes from the state rather than from a few pixels of a 64² frame."""
    conditioning: str = "attention"
    """"language": Baseline 1 (§3.3, Fig. 8), the averaged word embedding of the sentence through a
    dense layer to ``language_feature_dim``; it needs only a camera, the state and the task (any
    LeRobot dataset). "attention": Ours (§3.4, Fig. 7), LanguagePolicies' 44-d attention context
    [attended detection row ; sentence ; start joints] of the first frame; it needs the detections
    ``observation.objects`` (lerobot-lang's builders write them), checked when the config is validated."""
    image_key: str | None = None
    """Camera feature to read (e.g. ``observation.images.top``); None takes the first image feature
    that is not a training-only ASOR stream (``<cam>_asor_*``)."""
    image_size: int = 128
    """Square side the frames are resized to before the trunk (paper 224, §4.4; see the docstring)."""
    backbone: str = "resnet18"
    """The image trunk: "resnet18" (the paper's, Fig. 7/8) or "small" (the CPU preset's four-conv
    trunk, 128 features: ``configs/train/fcvn_tabletop_pick_cpu.yaml``)."""
    small_pooling: str = "mean"
    """How the "small" trunk turns its last (128, side/16, side/16) map into a vector: "mean" (global
    average, 128 features), "spatial_softmax" (lerobot's ``SpatialSoftmax``: each of 64 learned
    keypoints' expected image position, 128 features; Levine et al. 2016 / Finn et al. 2016, kept
    for *where* things are) or "flatten" (the whole map)."""
    backbone_weights_path: str | None = None
    """Optional torchvision ResNet-18 state dict (e.g. ImageNet's ``resnet18-f37072fd.pth``), read
    when a fresh policy is built (``backbone="resnet18"`` only). None: random initialisation (nothing
    is downloaded)."""
    image_dims: list[int] | None = None
    """Dense widths after the 1024-d [f(t-1) ; f(t)] feature, before the concatenation. None: the
    paper's (Fig. 7: 512, 256, 128, 44; Fig. 8: 512, 300). For "attention" the last width must equal
    the attention vector's (44)."""
    head_dims: list[int] | None = None
    """Dense widths after the concatenation, before the 7-d output. None: the paper's (Fig. 7: 32;
    Fig. 8: 128, 64, 32)."""
    language_feature_dim: int = 64
    """Baseline 1: the sentence embedding's dense layer width (§4.4: 300 -> 64)."""

    # Attention module (LanguagePolicies', reused; its sizes must match a loaded checkpoint).
    attention_checkpoint: str | None = None
    """A trained ``languagepolicies`` checkpoint folder (``.../pretrained_model``) whose language and
    attention weights initialise the attention module when a fresh policy is built (§4.4 pre-computes
    the attention vector with a separately trained model). None: trained jointly from scratch."""
    freeze_attention: bool = True
    """With ``attention_checkpoint``: keep the loaded attention fixed (as the paper's pre-computed
    vector). Ignored when the attention is trained jointly."""
    attention_loss_weight: float = 1.0
    """Joint training: weight of LP's attention cross-entropy against the target's detection row."""
    text_encoder: str = "minilm"
    """Word embeddings of the attention module's GRU (LP's ``text_encoder``)."""
    max_tokens: int = 15
    """Tokens per sentence (LP 15), for both the averaged embedding and the attention module."""
    language_units: int = 32
    """GRU width of the attention module's sentence encoder (LP 32; the 44 = 5 + 32 + 7)."""
    attention_units: int = 64
    """Top-down attention width (LP 64)."""
    min_norm_range: float = 0.05
    """Min-max ranges narrower than this are widened (LP's processor rule)."""

    optimizer_lr: float = 1e-4
    """Adam learning rate (not stated by the paper)."""
    optimizer_grad_clip_norm: float = 10.0
    """Gradient clipping of lerobot's training loop."""
    optimizer_fused: bool = False
    """true: torch's fused Adam kernel (``common.optimizers``; 6-14 ms -> 1.3-4 ms a step on the CPU presets, the
    same update to float tolerance, but not bit for bit: a 2-demo memorise test replayed 1 of 2 with it, 2 of 2 without);
    false (default): torch's per-tensor loop, as lerobot's presets."""

    def __post_init__(self):
        super().__post_init__()
        if self.conditioning not in CONDITIONINGS:
            raise ValueError(f"conditioning must be one of {CONDITIONINGS}, got {self.conditioning!r}")
        if self.backbone not in BACKBONES:
            raise ValueError(f"backbone must be one of {BACKBONES}, got {self.backbone!r}")
        if self.small_pooling not in SMALL_POOLINGS:
            raise ValueError(f"small_pooling must be one of {SMALL_POOLINGS}, got {self.small_pooling!r}")
        if self.backbone_weights_path and self.backbone != "resnet18":
            raise ValueError(f"backbone_weights_path is a ResNet-18 state dict; backbone is {self.backbone!r}")
        self.check_action_chunks()
        low = 32 if self.backbone == "resnet18" else 16
        if self.image_size < low:
            raise ValueError(f"image_size must be >= {low} ({self.backbone} downsamples {low}x), got {self.image_size}")

    def get_optimizer_preset(self) -> FusedAdamConfig:
        return FusedAdamConfig(lr=self.optimizer_lr, grad_clip_norm=self.optimizer_grad_clip_norm, fused=self.optimizer_fused)

    def get_scheduler_preset(self) -> None:
        return None

    def set_dataset_feature_metadata(self, features: dict) -> None:
        """lerobot's ``make_policy`` hook (the dataset's features, with their names): decides the shared range."""
        resolve_shared_range(self, features)

    def validate_features(self) -> None:
        if self.camera_key is None:
            raise ValueError(f"FCVN needs a camera input, got {sorted(self.input_features)}")
        if self.image_key is not None and self.image_key not in self.image_features:
            raise ValueError(f"image_key {self.image_key!r} is not an input; cameras: {sorted(self.image_features)}")
        if self.action_feature is None:
            raise ValueError("FCVN needs an 'action' output feature")
        objects = self.input_features.get(OBS_OBJECTS)
        if objects is not None and (problem := objects_shape_problem(objects.shape)):
            raise ValueError(problem)
        if self.residual_action:
            state = self.input_features.get(OBS_STATE)
            if state is None or state.shape[0] < self.action_dim or not resolve_shared_range(self):
                raise ValueError("residual_action=true adds the predicted change to the normalised joints: it needs "
                                 f"{OBS_STATE!r} to hold the action's joints with one shared min-max range; set "
                                 "--policy.residual_action=false")
        if self.state_input and OBS_STATE not in self.input_features:
            raise ValueError(f"state_input=true feeds the joints {OBS_STATE!r} to the head; the inputs are "
                             f"{sorted(self.input_features)}: set --policy.state_input=false")
        if self.conditioning == "attention":
            if objects is None:  # LP's attention attends over detection rows: say what to do (one line)
                raise ValueError(missing_detections_message("fcvn --policy.conditioning=attention"))
            if OBS_STATE not in self.input_features:
                raise ValueError(f"conditioning='attention' needs the input {OBS_STATE!r}, "
                                 f"got {sorted(self.input_features)}")
            if self.image_widths[-1] != self.attention_dim:
                raise ValueError(f"the last image width ({self.image_widths[-1]}) must equal the attention "
                                 f"vector's {self.attention_dim} (Fig. 7 concatenates 44 with 44)")

    @property
    def camera_key(self) -> str | None:
        """``image_key``, else the first camera that is not an ASOR stream (None: no camera)."""
        return pick_camera(self.image_features, self.image_key)

    @property
    def action_dim(self) -> int:
        return self.action_feature.shape[0]

    @property
    def attention_dim(self) -> int:
        """LP's context: attended row (5) + sentence (language_units) + start state."""
        return OBJECT_ROW_DIM + self.language_units + self.input_features[OBS_STATE].shape[0]

    @property
    def image_widths(self) -> list[int]:
        if self.image_dims is not None:
            return list(self.image_dims)
        paper = PAPER_ATTENTION_IMAGE_DIMS if self.conditioning == "attention" else PAPER_LANGUAGE_IMAGE_DIMS
        return list(paper)

    @property
    def head_widths(self) -> list[int]:
        if self.head_dims is not None:
            return list(self.head_dims)
        return list(PAPER_ATTENTION_HEAD_DIMS if self.conditioning == "attention" else PAPER_LANGUAGE_HEAD_DIMS)

    @property
    def observation_delta_indices(self) -> list[int]:
        return [-1, 0]

    @property
    def action_delta_indices(self) -> list[int] | None:
        return None if self.chunk_size == 1 else list(range(self.chunk_size))

    @property
    def reward_delta_indices(self) -> None:
        return None
