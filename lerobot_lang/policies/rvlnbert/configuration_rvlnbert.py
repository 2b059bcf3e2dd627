"""Configuration of the recurrent VLN-BERT-style policy (``--policy.type=rvlnbert``).

Hong et al., "VLN BERT: A Recurrent Vision-and-Language BERT for Navigation" (seed 004, appendix B)
and the design of its code (seed-systems-facts §5.1), transferred to the tabletop: one learned state
token carried through time, object tokens from the detection rows, a continuous joint head.
Widths are scaled far down from BERT's 768 so that a step fits a 20 Hz loop on one CPU core.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig
from lerobot.utils.constants import OBS_STATE

from lerobot_lang.policies.common.constants import OBS_OBJECTS, objects_shape_problem
from lerobot_lang.policies.common.features import (
    ActionChunkFields,
    ResidualActionFields,
    check_inference_memory,
    pick_camera,
    resolve_shared_range,
)
from lerobot_lang.policies.common.optimizers import FusedAdamWConfig
from lerobot_lang.policies.common.processor_minmax import minmax_normalization_mapping


@PreTrainedConfig.register_subclass("rvlnbert")
@dataclass
class RVLNBertConfig(ActionChunkFields, ResidualActionFields, PreTrainedConfig):
    """Recurrent state-token transformer: instruction once, then per step state + object/patch tokens.

    Inputs: ``observation.state`` (joints + gripper, min-max normalised), ``observation.objects``
    (LP's six detection rows, float32[30], ``[class_id, ymin, xmin, ymax, xmax]``, raw), optionally one camera for a few
    patch tokens, and the batch's ``task``. Output: the next normalised joint state (``action``).
    On a dataset without ``observation.objects`` (any LeRobot dataset) the camera's patch tokens are
    the only visual tokens and the target-selection loss is off; a camera is then required.

    Training under unmodified ``lerobot-train`` (truncated BPTT over windows): every sampled frame t
    comes with the ``n_steps`` frames t-n+1..t (``observation_delta_indices`` and
    ``action_delta_indices``). ``forward`` starts the state token at the instruction's [CLS] output at
    the window's first frame and runs the window step by step, back-propagating through it. Frames
    before the episode start (lerobot's ``*_is_pad``) keep the state at [CLS] and carry no loss, so a
    window at an episode's start is exact; a later window starts from [CLS] instead of the true
    carried state (the truncation). At inference (``inference_memory``) the state is carried across
    ``select_action`` calls from the episode's first step (``carry``, the paper's and the default), or
    each step reruns the last ``n_steps`` observations from [CLS], the windows training saw
    (``window``); ``reset()`` forgets either.
    """

    n_obs_steps: int = 1
    """lerobot's field; the window comes from ``observation_delta_indices`` instead."""
    normalization_mapping: dict[str, NormalizationMode] = field(default_factory=minmax_normalization_mapping)
    """State and action get LP's widened min-max range (``common.processor_minmax``: one shared range
    when they name the same joints); detection rows stay raw (their boxes are already in [0, 1]);
    images keep [0, 1]."""
    shared_state_action_range: bool | None = None
    """One min-max range for state and action (LP's rule) or one each. None: decided when the policy
    is built from a dataset, True when ``observation.state`` and ``action`` name the same joints in
    the same order (the dataset's feature names), and saved in config.json."""

    residual_action: bool | None = False
    """Our addition: the action head predicts the next command's change from the current normalised
    joints (action = q_t + head(s_t)) instead of the command itself, so the joints need not pass
    through the state token's tanh and LayerNorms to come out exact. Needs the state and the action
    to share one min-max range (lang_tabletop does). None: True exactly when they do, resolved when
    the policy is built and saved in config.json."""

    n_steps: int = 8
    """Training window (truncated BPTT length). VLN-BERT trains on whole episodes of <= 15 actions."""
    inference_memory: str = "carry"
    """How the state token reaches step t at inference. ``carry`` (VLN-BERT's): s_t is carried over
    the whole episode, which truncated-BPTT training shows only for an episode's first ``n_steps``
    frames. ``window`` (ours): every step reruns the last ``n_steps`` observations from the
    instruction's [CLS] state, exactly the windows training sees (``n_steps`` model steps per control
    step). The same memorise checkpoint replayed its demos equally either way (RESULTS.md, issue 15)."""
    restart_on_new_command: bool = True
    """When a batch element's ``task`` changes mid-episode (a counter-order, the next sub-task's
    command), its instruction is encoded again and its state token starts over from the new [CLS]
    (its queued chunk commands are dropped). False: the first instruction is kept for the whole
    episode, as VLN-BERT's navigation episodes have one."""

    # Widths (VLN-BERT: 768-d, 12 heads, 9 language + 4 cross-modal layers; scaled down).
    d_model: int = 64
    """Token width."""
    n_heads: int = 4
    """Attention heads."""
    ffn_dim: int = 128
    """Feed-forward width of every layer."""
    n_language_layers: int = 2
    """Layers of the instruction transformer (run once per episode; PREVALENT 9)."""
    n_layers: int = 2
    """L cross-modal layers per step (cross-attend to language, self-attend, FFN; PREVALENT 4)."""
    dropout: float = 0.1
    """Dropout in the transformer layers."""
    max_tokens: int = 24
    """Instruction tokens (MiniLM WordPiece) after [CLS]; longer sentences are truncated."""

    # Per-step tokens.
    image_key: str | None = None
    """Camera for the patch tokens; None takes the first image feature that is not a training-only
    ASOR stream (``<cam>_asor_*``), if any."""
    use_image: bool = True
    """False: object tokens only (no patch tokens, no camera needed)."""
    image_size: int = 64
    """Square side the frame is resized to before the patch encoder."""
    patch_grid: int = 2
    """Patch tokens per step = patch_grid**2 (a small conv net pooled to a grid)."""

    # Losses.
    target_loss_weight: float = 0.5
    """Auxiliary cross-entropy of the state->object attention logits against the target's row
    (as LP's attention loss; the target-selection decision of B.2)."""

    optimizer_lr: float = 3e-4
    """AdamW learning rate (VLN-BERT 1e-5 at 768-d; a smaller model trains faster)."""
    optimizer_weight_decay: float = 1e-4
    """AdamW weight decay."""
    optimizer_grad_clip_norm: float = 10.0
    """Gradient clipping of lerobot's training loop."""
    optimizer_fused: bool = False
    """true: torch's fused AdamW kernel (``common.optimizers``; 6-14 ms -> 1.3-4 ms a step on the CPU presets, the
    same update to float tolerance, but not bit for bit: a 2-demo memorise test replayed 1 of 2 with it, 2 of 2 without);
    false (default): torch's per-tensor loop, as lerobot's presets."""
    min_norm_range: float = 0.05
    """Min-max ranges narrower than this are widened (LP's processor rule)."""

    def __post_init__(self):
        super().__post_init__()
        if self.n_steps < 1:
            raise ValueError(f"n_steps must be >= 1, got {self.n_steps}")
        check_inference_memory(self.inference_memory)
        self.check_action_chunks()
        if self.d_model % self.n_heads:
            raise ValueError(f"d_model ({self.d_model}) must be divisible by n_heads ({self.n_heads})")

    def get_optimizer_preset(self) -> FusedAdamWConfig:
        return FusedAdamWConfig(lr=self.optimizer_lr, weight_decay=self.optimizer_weight_decay,
                           grad_clip_norm=self.optimizer_grad_clip_norm, fused=self.optimizer_fused)

    def get_scheduler_preset(self) -> None:
        return None

    def set_dataset_feature_metadata(self, features: dict) -> None:
        """lerobot's ``make_policy`` hook (the dataset's features, with their names): decides the shared range."""
        resolve_shared_range(self, features)

    def validate_features(self) -> None:
        if OBS_STATE not in self.input_features:
            raise ValueError(f"rvlnbert needs the input {OBS_STATE!r}, got {sorted(self.input_features)}")
        if not self.uses_detections and self.camera_key is None:
            raise ValueError(f"rvlnbert needs the detections {OBS_OBJECTS!r} or a camera for its patch tokens "
                             f"(with --policy.use_image=true), got {sorted(self.input_features)}")
        objects = self.input_features.get(OBS_OBJECTS)
        if objects is not None and (problem := objects_shape_problem(objects.shape)):
            raise ValueError(problem)
        if self.action_feature is None:
            raise ValueError("rvlnbert needs an 'action' output feature")
        if self.use_image and self.image_key is not None and self.image_key not in self.image_features:
            raise ValueError(f"image_key {self.image_key!r} is not an input; cameras: {sorted(self.image_features)}")

    @property
    def camera_key(self) -> str | None:
        """The camera read for patch tokens, or None (no image, or ``use_image=False``)."""
        if not self.use_image:
            return None
        return pick_camera(self.image_features, self.image_key)

    @property
    def uses_detections(self) -> bool:
        """Object tokens from ``observation.objects`` (and the target-selection loss), when the dataset has it."""
        return OBS_OBJECTS in self.input_features

    @property
    def state_dim(self) -> int:
        return self.input_features[OBS_STATE].shape[0]

    @property
    def action_dim(self) -> int:
        return self.action_feature.shape[0]

    @property
    def observation_delta_indices(self) -> list[int]:
        return list(range(1 - self.n_steps, 1))

    @property
    def action_delta_indices(self) -> list[int]:
        """The window's commands, and with ``chunk_size`` > 1 the last frame's chunk: frame k's chunk is
        entries k .. k + chunk_size - 1."""
        return list(range(1 - self.n_steps, self.chunk_size))

    @property
    def reward_delta_indices(self) -> None:
        return None
