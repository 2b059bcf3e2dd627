"""Configuration of the LanguagePolicies policy (``--policy.type=languagepolicies``).

A PyTorch port of Stepputtis et al., NeurIPS 2020 (``ir-lab/LanguagePolicies``), with the
adaptive variant of seed 002. Numbers marked "LP" are the shipped code's (seed-systems-facts §1.2-1.5).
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
    missing_detections_message,
    resolve_shared_range,
)
from lerobot_lang.policies.common.lp_network import check_object_encoding
from lerobot_lang.policies.common.optimizers import FusedAdamConfig
from lerobot_lang.policies.common.processor_minmax import minmax_normalization_mapping
from lerobot_lang.policies.common.text_encoding import check_text_encoder

TRAJECTORY_SAMPLING = ("frames", "uniform")


@PreTrainedConfig.register_subclass("languagepolicies")
@dataclass
class LanguagePoliciesConfig(PreTrainedConfig):
    """LanguagePolicies: sentence + detections -> attention -> a motor-primitive controller.

    Inputs: ``observation.state`` (joints + gripper, min-max normalised), ``observation.objects``
    (N detection rows ``[class_id, ymin, xmin, ymax, xmax]``, not normalised, as LP) and the batch's
    ``task`` sentence. Output: the next normalised joint state, executed as the action. Camera
    images are ignored (the detections stand in for LP's offline Faster R-CNN).

    Whole-episode training under unmodified ``lerobot-train``: the policy reads the dataset's data
    parquet files and its sidecar's episode entries (given ``dataset_meta``) into an episode cache
    (``common.episodes``); every sampled frame only contributes its ``episode_index``, and
    ``forward`` trains on that whole episode from its start (LP trains on whole trajectories, §1.6).
    lerobot samples frames uniformly, so episodes are drawn in proportion to their length (LP draws
    them uniformly).

    Normalisation: one min-max range per dimension shared by ``observation.state`` and ``action``
    (LP normalises inputs and targets with one table, §1.6), widened to ``min_norm_range`` where a
    joint never moves (see ``common.processor_minmax.lp_minmax_stats``). lerobot's MIN_MAX maps
    to [-1, 1]; any affine rescaling of the targets is absorbed by the linear basis weights.
    """

    # Input / output structure.
    n_obs_steps: int = 1
    """One observation per step (the controller's GRU carries the history)."""
    normalization_mapping: dict[str, NormalizationMode] = field(default_factory=minmax_normalization_mapping)
    """LP min-max for state and action; images unused. ``observation.objects`` is typed STATE by
    lerobot but the processor leaves it raw (``normalize_observation_keys``)."""
    shared_state_action_range: bool | None = None
    """One min-max range for state and action (LP's rule) or one each. None: decided when the policy
    is built from a dataset, True when ``observation.state`` and ``action`` name the same joints in
    the same order (the dataset's feature names), and saved in config.json."""

    # Language.
    text_encoder: str = "minilm"
    """Word embeddings: "minilm" (frozen all-MiniLM-L6-v2 token table, 384-d, WordPiece), "glove"
    (LP's frozen GloVe-50 from ``glove_path``) or "learned" (an embedding over our vocabulary).
    Frozen tables are re-read from their source at init and are not stored in the checkpoint."""
    glove_path: str | None = None
    """GloVe text file (``word v1 ... v50`` per line, e.g. glove.6B.50d.txt); needed for "glove",
    at training and at evaluation time."""
    glove_max_words: int = 300_000
    """LP loads only the first 300,000 GloVe lines (§1.1)."""
    learned_embedding_dim: int = 50
    """Width of the "learned" embedding (50 = GloVe's)."""
    max_tokens: int = 15
    """Tokens per sentence, LP's 15; longer sentences are truncated. Our pick_pour commands reach
    20 WordPiece tokens (18 words): raise it (e.g. 24) for pick_pour."""
    language_units: int = 32
    """GRU width of the sentence encoder (LP 32)."""

    # Perception and controller (LP sizes, §1.2).
    attention_units: int = 64
    """Top-down attention width (LP 64)."""
    controller_units: int = 32
    """GRUCell width of the feedback controller (LP 32)."""
    n_basis: int = 11
    """Gaussian basis functions per joint (LP 11)."""
    basis_variance: float = 0.012
    """Variance of each (unnormalised) Gaussian basis (LP 0.012)."""
    dropout: float = 0.25
    """Dropout of the duration head, also the MC-dropout rate at inference (LP 0.25)."""

    object_encoding: str = "scalar"
    """How the attention reads a detection row's class id. "scalar": as one number, LP's choice (ids
    1..23 differ by little, so neighbouring objects are hard to tell apart). "onehot" (ours): a one-hot
    over the 24 ids beside the box; the context keeps LP's raw rows."""

    # Trajectories.
    max_length: int = 256
    """T: steps per training trajectory (LP 350). Episodes are edge-padded to T, longer ones are
    linearly resampled to T (LP, §1.6); the duration target is length / T. Our demos are 40-220
    steps at 20 Hz; 256 covers pick, pour and push, pick_pour can exceed it. The trajectory, phase
    and smoothness losses are means over all T steps, so T much longer than the demos weakens them
    against the attention loss (LP's lengths are 0.3-1.2 T): pick data trains better with T = 96."""
    min_norm_range: float = 0.05
    """Min-max ranges narrower than this (a joint that never moves, e.g. wrist 3 in pick data) are
    widened to it, so sensor noise is not blown up to the full [-1, 1] range."""

    # Losses (LP weights and per-dimension trajectory weights, §1.4).
    attention_loss_weight: float = 1.0
    """Cross-entropy of the attention against the target's detection slot(s)."""
    trajectory_loss_weight: float = 5.0
    """Weighted squared error of the next-state trajectory, averaged over all T steps."""
    phase_loss_weight: float = 1.0
    """Squared error of the phase against linspace(0, 1, length)."""
    weight_smoothness_loss_weight: float = 50.0
    """Squared change of the basis weights between consecutive steps."""
    dt_loss_weight: float = 14.0
    """Squared error of the duration ``dt`` against length / T."""
    trajectory_dim_weights: list[float] = field(default_factory=lambda: [3.0, 3.0, 3.0, 1.0, 0.5, 1.0, 0.1])
    """Per-dimension weights of the trajectory loss (6 joints + gripper)."""

    # Language augmentation.
    task_aug_prob: float = 0.5
    """Probability that ``forward`` trains on one of the episode's ``task_aug`` paraphrases instead
    of its sentence (read from the sidecar; lerobot itself only ever passes the canonical task)."""

    train_on_subtasks: bool = False
    """Train on each sub-task (the dataset's ``subtask`` rows: for pick_pour the pick, then the pour)
    as its own trajectory with its own sentence, as LP's data is organised, instead of on whole
    episodes. Evaluate such a model with LP's two commands (``--env.subtask_commands=true``)."""

    trajectory_sampling: str = "frames"
    """Which trajectories a training step trains on. "frames": those of the frames lerobot's sampler
    drew (each frame stands for its episode, or its sub-task), so a trajectory is drawn in proportion
    to its length (pick_pour sub-tasks: the picks get about a third of the draws). "uniform": LP's
    own sampling, every trajectory equally often: ``trajectory_batch_size`` of them drawn uniformly
    from the whole dataset (torch's RNG, seeded by lerobot-train); the frames then only pace the
    steps, so a small ``--batch_size`` keeps lerobot's data loading cheap."""
    trajectory_batch_size: int = 0
    """Trajectories per training step with ``trajectory_sampling="uniform"`` (0: lerobot's batch size)."""

    # Inference.
    mc_samples: int = 250
    """MC-dropout samples per step (LP 250), run as one batch; the action is their mean and their
    std is kept in ``policy.last_confidence``."""
    stop_phase: float = 1.0
    """Once the predicted phase reaches this, the policy holds its last action (LP test mode 1.0)."""
    adaptive: bool = False
    """Seed 002's adaptive model: perception (detections -> attention -> context) runs at every
    step and the sentence is re-encoded when a batch element's ``task`` changes (interjections);
    training then uses per-frame detections and the interjection's sentence from its frame on.
    False: LP's one-shot perception at the first step."""
    restart_on_new_command: bool = False
    """When a batch element's ``task`` changes (LP's next sub-task command, e.g. the pour after the
    pick), start a new LP run for it from the current state: new start joints, sentence,
    perception and phase, as LP's evaluator runs each command (the adaptive model then goes on
    perceiving every step). False: a one-shot model keeps its first command for the whole episode
    (LP's one-shot model), an adaptive one re-encodes the new command and carries on (seed 002's
    counter-orders). ``lerobot-lang bench --subtask-commands`` switches it on."""

    # Training preset (LP: Adam 1e-4, batch 16, no gradient clipping, §1.3).
    optimizer_lr: float = 1e-4
    """Adam learning rate (LP 1e-4)."""
    optimizer_betas: tuple[float, float] = (0.9, 0.999)
    """Adam betas (LP's Keras defaults)."""
    optimizer_eps: float = 1e-7
    """Keras' Adam epsilon."""
    optimizer_grad_clip_norm: float = 0.0
    """0 disables clipping, as LP."""
    optimizer_fused: bool = False
    """true: torch's fused Adam kernel (``common.optimizers``; 6-14 ms -> 1.3-4 ms a step on the CPU presets, the
    same update to float tolerance, but not bit for bit: a 2-demo memorise test replayed 1 of 2 with it, 2 of 2 without);
    false (default): torch's per-tensor loop, as lerobot's presets."""

    def __post_init__(self):
        super().__post_init__()
        check_text_encoder(self.text_encoder, self.glove_path)
        check_object_encoding(self.object_encoding)
        if self.mc_samples < 1:
            raise ValueError(f"mc_samples must be >= 1, got {self.mc_samples}")
        if not 0.0 <= self.task_aug_prob <= 1.0:
            raise ValueError(f"task_aug_prob must be in [0, 1], got {self.task_aug_prob}")
        if self.trajectory_sampling not in TRAJECTORY_SAMPLING:
            raise ValueError(f"trajectory_sampling must be one of {TRAJECTORY_SAMPLING}, got {self.trajectory_sampling!r}")
        if self.trajectory_batch_size < 0:
            raise ValueError(f"trajectory_batch_size must be >= 0, got {self.trajectory_batch_size}")
        if self.max_length < 2:
            raise ValueError(f"max_length must be >= 2, got {self.max_length}")
        if self.n_obs_steps != 1:
            raise ValueError(f"LanguagePolicies reads one observation per step, got n_obs_steps={self.n_obs_steps}")

    def get_optimizer_preset(self) -> FusedAdamConfig:
        return FusedAdamConfig(
            lr=self.optimizer_lr,
            betas=self.optimizer_betas,
            eps=self.optimizer_eps,
            grad_clip_norm=self.optimizer_grad_clip_norm,
            fused=self.optimizer_fused,
        )

    def get_scheduler_preset(self) -> None:
        return None

    def set_dataset_feature_metadata(self, features: dict) -> None:
        """lerobot's ``make_policy`` hook (the dataset's features, with their names): decides the shared range."""
        resolve_shared_range(self, features)

    def validate_features(self) -> None:
        state = self.input_features.get(OBS_STATE)
        objects = self.input_features.get(OBS_OBJECTS)
        if objects is None:  # LP's perception is a detector: inherent, so say what to do (one line)
            raise ValueError(missing_detections_message("languagepolicies"))
        if state is None:
            raise ValueError(f"LanguagePolicies needs the input {OBS_STATE!r}, got {sorted(self.input_features)}")
        if problem := objects_shape_problem(objects.shape):
            raise ValueError(problem)
        if self.action_feature is None or self.action_feature.shape != state.shape:
            raise ValueError("LanguagePolicies predicts the next state: the action must have the state's shape")
        if len(self.trajectory_dim_weights) != state.shape[0]:
            raise ValueError(f"trajectory_dim_weights needs {state.shape[0]} values (one per state dimension), "
                             f"got {len(self.trajectory_dim_weights)}")

    @property
    def state_dim(self) -> int:
        return self.input_features[OBS_STATE].shape[0]

    @property
    def n_detections(self) -> int:
        return self.input_features[OBS_OBJECTS].shape[0] // OBJECT_ROW_DIM

    @property
    def context_dim(self) -> int:
        """[attended detection row ; sentence ; start state]: LP's 44-d ``cfeatures``."""
        return OBJECT_ROW_DIM + self.language_units + self.state_dim

    @property
    def observation_delta_indices(self) -> None:
        return None

    @property
    def action_delta_indices(self) -> None:
        return None

    @property
    def reward_delta_indices(self) -> None:
        return None

