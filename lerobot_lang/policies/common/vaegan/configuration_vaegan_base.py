"""Configuration base of the VAE-GAN + LSTM-MDN family (``vaegan_mdn``, ``tfa``, ``asor_ia``, ``asor_ea``).

:class:`VaeGanMdnBaseConfig` holds the fields the four policy types share (not a policy type itself);
the training and inference they share is :mod:`.modeling_vaegan_base`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import FeatureType, NormalizationMode, PreTrainedConfig
from lerobot.optim import CosineDecayWithWarmupSchedulerConfig
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_lang.policies.common.constants import OBS_OBJECTS, objects_shape_problem
from lerobot_lang.policies.common.features import (
    ASOR_TARGET,
    ActionChunkFields,
    ResidualActionFields,
    check_inference_memory,
    missing_detections_message,
    pick_camera,
    resolve_shared_range,
)
from lerobot_lang.policies.common.optimizers import FusedAdamConfig, cosine_decay_preset
from lerobot_lang.policies.common.processor_minmax import minmax_normalization_mapping

from .task_codes import N_CLASSES, N_COLOURS, N_SHAPES

TASK_CODES = ("parse", "task_index")


@dataclass
class VaeGanMdnBaseConfig(ActionChunkFields, ResidualActionFields, PreTrainedConfig):
    """Fields shared by the four VAE-GAN + LSTM-MDN policies (not a policy type itself).

    Sizes: the authors use 128x128 frames, d_z = 64 and a density-8 conv tower (widths
    128-256-512-1024, §3.3); on our 2-core CPU budget we keep d_z = 64 and the 4-level tower but
    default to widths 16-32-64-64 (~1/16 of theirs) on 64x64 frames; any H, W divisible by 16 works.
    """

    n_obs_steps: int = 1
    """One observation per inference step (the LSTM carries the history)."""
    normalization_mapping: dict[str, NormalizationMode] = field(default_factory=minmax_normalization_mapping)
    """Images stay in [0, 1] (the generator's sigmoid range); state and action min-max to [-1, 1]
    (``common.processor_minmax``: one shared range when they name the same joints). Only
    ``observation.state`` among the observations is normalised; the detection rows stay raw."""
    shared_state_action_range: bool | None = None
    """One min-max range for state and action (LP's rule) or one each. None: decided when the policy
    is built from a dataset, True when ``observation.state`` and ``action`` name the same joints in
    the same order (the dataset's feature names), and saved in config.json."""
    camera_key: str | None = None
    """The camera the policy sees. None: the first camera among the input features that is not a
    training-only ASOR stream (``<cam>_asor_*``), resolved when the policy is built (saved in
    config.json); e.g. ``observation.images.top`` on our sim."""

    # The task (see ``task_codes``).
    task_code: str | None = None
    """How the task becomes a code: "parse" (the sentence parsed against the detected scene
    ``observation.objects``: a one-hot over the catalog's 23 target classes; our sim) or
    "task_index" (the instruction alone: a one-hot over the training dataset's task table, lerobot's
    ``meta/tasks``; any LeRobot dataset). None: "parse" when the dataset has ``observation.objects``,
    else "task_index"; resolved when the policy is built and saved in config.json."""
    task_vocabulary: list[str] | None = None
    """"task_index": the training dataset's task strings in ``task_index`` order, read from
    ``dataset_meta.tasks`` when the policy is built (saved in config.json). At inference a sentence
    not in it takes the code of the most similar task (MiniLM similarity, one warning)."""
    target_label_sizes: list[int] | None = None
    """(object labels, colour labels) of ``observation.asor_target``, read from the training dataset
    (its ``asor.json`` label lists, else the feature's max + 1) when an ASOR type trains on a dataset
    without detections; sizes the discriminator's and the attention's shape/colour heads."""

    # Visual network.
    image_size: int | None = None
    """Square side (a multiple of 16) the camera frames are resized to (bilinear) before the networks, in
    training and at inference; None keeps the dataset's size. The CPU presets use 32
    (``configs/train/<type>_tabletop_pick_cpu.yaml``); the authors' frames are 128x128."""
    latent_dim: int = 64
    """d_z, the primary latent encoding (ASOR/Pay-Attention 64; [56] used 256)."""
    widths: tuple[int, int, int, int] = (16, 32, 64, 64)
    """Channels of the four stride-2 conv levels of E, G (mirrored) and D (authors 128-256-512-1024)."""
    task_channels: int = 8
    """Feature maps the task one-hot is mapped to inside a task-conditioned encoder (Pay-Attention 7)."""

    # Motor network.
    motor_hidden: int = 100
    """LSTM width of each of the 3 layers (ASOR code 100; its README says 64)."""
    mdn_components: int = 20
    """K Gaussians of the MDN (TFA chapter: 20; the code uses 10 to train and 20 on the robot)."""
    mdn_sigma: str = "isotropic"
    """Each Gaussian's covariance: "isotropic" (one sigma over all outputs, the authors') or "diagonal"
    (one sigma per output, so the gripper's open/close jumps do not set the arm joints' sigma)."""
    mdn_readout: str = "mode"
    """The command read off the MDN at inference: "mode" (the authors', §3.3: the mean of the most
    probable Gaussian) or "mean" (ours: the mixture's mean, sum_k pi_k mu_k, which does not jump when
    the most probable Gaussian changes from one step to the next). Training is the same either way."""
    motor_latent: str = "sample"
    """What the motor network reads of each frame's encoding in training: "sample" (the authors': the
    reparameterised z = mu + sigma * eps, the one G decodes) or "mean" (mu_z, what it reads at
    inference). The encoder's sigma is at least e^-1 (its tanh-bounded log sigma, as the code), so
    "sample" trains the motor on latents noisier than inference's (RESULTS.md, issue 15 memorise)."""
    motor_keypoints: int = 0
    """K > 0 (ours, not the authors'): the encoder also gives the expected image coordinates of K learned
    maps over its middle features (lerobot's ``SpatialSoftmax``; after the task's maps in a
    task-conditioned encoder), and the motor network reads those 2K numbers beside z. The latent's
    fully connected head learns the training scenes' layouts (RESULTS.md, issues 15 and 16: TFA's latent
    places the target to 5.5 px in its 350 training scenes, 13.4 px in unseen ones); coordinates of a
    soft arg-max do not depend on the layout. 0: the authors' motor input [z ; task (; state)]."""
    motor_keypoints_film: bool = False
    """With ``motor_keypoints`` in a task-conditioned encoder (TFA, the ASOR types; ours): the task scales
    each channel the keypoints read (FiLM, ``ConvEncoder``), so a keypoint's map depends on the instructed
    object. False: task-blind keypoints, what the 2026-12-24 keypoint rows trained (the task's spatially
    constant maps shift every cell's logit alike and cancel in the soft arg-max)."""
    motor_uses_state: bool = True
    """Feed ``observation.state`` to the motor network besides [z ; task]. The AL5D had no
    proprioception; our sim gives the joints, so we use them (set False for the authors' input)."""
    residual_action: bool | None = None
    """Our addition (not the authors'): the MDN means are offsets from the current normalised state,
    i.e. the motor network predicts the next command's change. State and action share one min-max
    range (``common.processor_minmax``), so state + offset is the next command exactly. With absolute
    means a 400-step CPU run drifted 0.105 rad/step off the demos while "repeat the state" is 0.024
    off (RESULTS.md). Needs the state and the action to name the same joints (lang_tabletop does).
    None: True exactly when they do (``shared_state_action_range``), resolved when the policy is built."""
    sequence_length: int = 4
    """S frames per training sample over which the LSTM is unrolled (the authors' sequence 4)."""
    visual_loss_frames: int | None = None
    """Frames of each training window whose visual losses are computed (reconstruction, the GAN
    terms, D's step, the attention terms of the ASOR types' clutter-only streams): None, all
    ``sequence_length`` (the authors'); k, the window's last k. Every frame of the streams that feed
    the motor network is still encoded for it (and for the prior), so the LSTM still unrolls over the
    whole window; G and D see k / ``sequence_length`` of the frames. Ours, a CPU lever (RESULTS.md,
    issue 15: the conv passes of G and D are most of a step)."""
    inference_memory: str = "carry"
    """How the LSTM's state reaches step t at inference. ``carry`` (the authors'): the state is carried
    from step to step and reset every ``memory_reset_every`` steps, which training, unrolled over
    ``sequence_length`` frames from a zero state, never shows past step ``sequence_length``.
    ``window`` (ours): every step reruns the LSTM from a zero state over the last ``sequence_length``
    frames' inputs (the episode's first frame repeated before it, as lerobot pads a window), exactly
    the unrolls training shows. The same memorise checkpoints replayed their demos about equally
    either way (RESULTS.md, issue 15)."""
    memory_reset_every: int = 60
    """Inference with ``inference_memory=carry``: reset the LSTM state every this many steps (authors 60)."""
    min_norm_range: float = 0.05
    """Min-max ranges narrower than this (a joint that never moves) are widened to it."""

    # Loss weights (L_G = L_GD + L_rec + L_prior + L_motor, eq 4.9 text; ours, see the README: the
    # authors' weights are tied to their per-128x128x3x60 normalisers, §3.4).
    adversarial_weight: float = 0.1
    """L_GD (eqs 4.5 / 5.4): the generator's images must be classified as the target's shape/colour."""
    feature_matching_weight: float = 1.0
    """L_fea (eqs 4.6 / 5.6): MSE of D's last conv features of generated vs real images."""
    reconstruction_weight: float = 10.0
    """L_rec (eqs 4.8 / 5.5): per-pixel MSE of each reconstruction against its target."""
    prior_weight: float = 1e-3
    """L_prior (eqs 4.7 / 5.7): KL(E(x) || N(0, 1)), summed over d_z."""
    motor_weight: float = 1.0
    """L_motor (eq 4.9): MDN negative log-likelihood of the next command (normalised joints)."""

    # Optimisers (Pay-Attention code: Adam 1e-4, weight decay 1e-5, §4.1).
    optimizer_lr: float = 1e-4
    """Adam learning rate of E, G, the motor network (and attention): lerobot's optimizer."""
    optimizer_betas: tuple[float, float] = (0.9, 0.999)
    """Adam betas of both optimisers."""
    optimizer_weight_decay: float = 1e-5
    """Adam weight decay (authors 1e-5 on all nets)."""
    optimizer_grad_clip_norm: float = 100.0
    """lerobot's gradient clipping of the G/E/motor step (0 disables). One norm covers E, G and the
    motor net; at 10 the MDN's gradient (norm 57-96 in a first run) scaled the visual nets' share
    down 6-10x, so the default leaves room above the usual norm."""
    optimizer_fused: bool = False
    """true: torch's fused Adam kernel (``common.optimizers``; 6-14 ms -> 1.3-4 ms a step on the CPU presets, the
    same update to float tolerance, but not bit for bit: a 2-demo memorise test replayed 1 of 2 with it, 2 of 2 without);
    false (default): torch's per-tensor loop, as lerobot's presets; D's Adam follows it."""
    discriminator_lr: float = 1e-4
    """Learning rate of the discriminator's private Adam (stepped inside ``forward``)."""
    scheduler_decay_steps: int = 0
    """0 (default, the authors'): a constant learning rate. N > 0 (ours): lerobot's cosine decay of the
    G/E/motor learning rate from ``optimizer_lr`` to ``scheduler_decay_lr`` over the first N steps,
    then flat (``common.optimizers.cosine_decay_preset``); D's rate stays constant. A lever for
    time-boxed runs: a constant 1e-3 leaves Adam's noise in the replayed commands (RESULTS.md, issue 15)."""
    scheduler_decay_lr: float = 1e-5
    """The learning rate the cosine decay ends at (``scheduler_decay_steps`` > 0)."""

    def __post_init__(self):
        super().__post_init__()
        if self.mdn_sigma not in ("isotropic", "diagonal"):
            raise ValueError(f"mdn_sigma must be 'isotropic' or 'diagonal', got {self.mdn_sigma!r}")
        if self.mdn_readout not in ("mode", "mean"):
            raise ValueError(f"mdn_readout must be 'mode' or 'mean', got {self.mdn_readout!r}")
        if self.motor_latent not in ("sample", "mean"):
            raise ValueError(f"motor_latent must be 'sample' or 'mean', got {self.motor_latent!r}")
        if self.motor_keypoints < 0:
            raise ValueError(f"motor_keypoints must be 0 (off) or a number of keypoints, got {self.motor_keypoints}")
        check_inference_memory(self.inference_memory)
        self.check_action_chunks()
        if self.scheduler_decay_steps < 0 or self.scheduler_decay_lr < 0:
            raise ValueError(f"scheduler_decay_steps and scheduler_decay_lr must be >= 0, got "
                             f"{self.scheduler_decay_steps} and {self.scheduler_decay_lr}")
        if self.sequence_length < 1 or self.memory_reset_every < 1:
            raise ValueError("sequence_length and memory_reset_every must be >= 1")
        if self.visual_loss_frames is not None and not 1 <= self.visual_loss_frames <= self.sequence_length:
            raise ValueError(f"visual_loss_frames must be None or 1..sequence_length ({self.sequence_length}), "
                             f"got {self.visual_loss_frames}")
        if self.n_obs_steps != 1:
            raise ValueError(f"the VAE-GAN family reads one observation per step, got n_obs_steps={self.n_obs_steps}")

    @property
    def training_streams(self) -> tuple[str, ...]:
        """Suffixes of the extra camera streams (``<camera_key><suffix>``) that training needs."""
        return ()

    def stream_key(self, suffix: str) -> str:
        return f"{self.camera_key}{suffix}"

    def get_optimizer_preset(self) -> FusedAdamConfig:
        return FusedAdamConfig(lr=self.optimizer_lr, betas=self.optimizer_betas, weight_decay=self.optimizer_weight_decay,
                          grad_clip_norm=self.optimizer_grad_clip_norm, fused=self.optimizer_fused)

    def get_scheduler_preset(self) -> CosineDecayWithWarmupSchedulerConfig | None:
        return cosine_decay_preset(self.optimizer_lr, self.scheduler_decay_steps, self.scheduler_decay_lr)

    def set_dataset_feature_metadata(self, features: dict) -> None:
        """lerobot's ``make_policy`` hook (the dataset's features, with their names): decides the shared range."""
        resolve_shared_range(self, features)

    def validate_features(self) -> None:
        """Checks the features and resolves ``camera_key``, ``task_code``, the shared range and ``residual_action``."""
        self.camera_key = pick_camera(self.image_features, self.camera_key)
        if self.camera_key is None:
            raise ValueError(f"{self.type} needs a camera input (an observation.images.* feature); "
                             f"got {sorted(self.input_features)}")
        if self.task_code is None:
            self.task_code = "parse" if OBS_OBJECTS in self.input_features else "task_index"
        if self.task_code not in TASK_CODES:
            raise ValueError(f"task_code must be one of {TASK_CODES}, got {self.task_code!r}")
        if self.task_code == "parse" and OBS_OBJECTS not in self.input_features:
            raise ValueError(missing_detections_message(f"{self.type} --policy.task_code=parse") +
                             " Or code the task from the instruction: --policy.task_code=task_index.")
        missing = [k for k in (self.camera_key, OBS_STATE) if k not in self.input_features]
        if missing:
            raise ValueError(f"{self.type} needs the inputs {missing}; got {sorted(self.input_features)}")
        objects = self.input_features.get(OBS_OBJECTS)
        if objects is not None and (problem := objects_shape_problem(objects.shape)):
            raise ValueError(problem)
        camera = self.input_features[self.camera_key]
        if camera.type != FeatureType.VISUAL or len(camera.shape) != 3 or camera.shape[1] % 16 or camera.shape[2] % 16:
            raise ValueError(f"{self.camera_key} must be a (C, H, W) image with H, W divisible by 16, got {camera.shape}")
        if self.image_size is not None and (not isinstance(self.image_size, int) or self.image_size < 16
                                            or self.image_size % 16):
            raise ValueError(f"image_size must be a multiple of 16 (four stride-2 levels), got {self.image_size!r}")
        for key in map(self.stream_key, self.training_streams):
            if key not in self.input_features or self.input_features[key].shape != camera.shape:
                raise ValueError(f"{self.type} trains on {key} with the shape of {self.camera_key} {camera.shape} "
                                 "(made by `lerobot-lang augment asor`); it is missing or shaped differently")
        if self.action_feature is None:
            raise ValueError(f"{self.type} needs an {ACTION!r} output feature")
        shared = resolve_shared_range(self)
        if self.residual_action is None:
            self.residual_action = shared and self.state_dim >= self.action_dim
        if self.residual_action and not shared:
            raise ValueError("residual_action=true adds the MDN's offsets to the normalised state: it needs "
                             "observation.state and action to name the same joints (one shared min-max range); "
                             "set --policy.residual_action=false")
        if self.residual_action and self.state_dim < self.action_dim:
            raise ValueError(f"residual_action needs observation.state ({self.state_dim}) to hold the "
                             f"{self.action_dim} action joints; set --policy.residual_action=false")

    @property
    def target_labels(self) -> str:
        """Where the discriminator's (shape, colour) labels of the target come from: "catalog" (the
        parsed target's catalog class), "asor_target" (the ASOR types on a dataset without
        detections: ``observation.asor_target``, the pasted target of the ASOR streams) or "task"
        (the task code as the shape label, one colour)."""
        if self.task_code == "parse":
            return "catalog"
        if self.training_streams and ASOR_TARGET in self.input_features:
            return "asor_target"
        return "task"

    @property
    def task_dim(self) -> int:
        """Width of the task one-hot: the catalog's 23 classes, or the task table's size."""
        if self.task_code == "parse":
            return N_CLASSES
        if not self.task_vocabulary:
            raise ValueError(f"{self.type} with task_code='task_index' needs the training dataset's task table: "
                             "build the policy with dataset_meta (lerobot's make_policy passes it)")
        return len(self.task_vocabulary)

    @property
    def label_sizes(self) -> tuple[int, int]:
        """(shape labels, colour labels) of the discriminator's heads (each + 1 for "fake")."""
        if self.target_labels == "catalog":
            return N_SHAPES, N_COLOURS
        if self.target_labels == "asor_target":
            if not self.target_label_sizes:
                raise ValueError(f"{self.type} reads {ASOR_TARGET}: build the policy with dataset_meta "
                                 "(lerobot's make_policy passes it) or set --policy.target_label_sizes")
            return int(self.target_label_sizes[0]), int(self.target_label_sizes[1])
        return self.task_dim, 1

    @property
    def image_shape(self) -> tuple[int, int, int]:
        """(C, H, W) of the frames the networks see: the dataset's, or ``image_size`` square."""
        channels, height, width = self.input_features[self.camera_key].shape
        return (channels, self.image_size, self.image_size) if self.image_size else (channels, height, width)

    @property
    def state_dim(self) -> int:
        return self.input_features[OBS_STATE].shape[0]

    @property
    def action_dim(self) -> int:
        return self.action_feature.shape[0]

    @property
    def observation_delta_indices(self) -> list[int] | None:
        return list(range(1 - self.sequence_length, 1)) if self.sequence_length > 1 else None

    @property
    def action_delta_indices(self) -> list[int] | None:
        """The window's commands, and with ``chunk_size`` > 1 the last frame's chunk (frame k's chunk is
        entries k .. k + chunk_size - 1; each MDN component is then a Gaussian over a whole chunk)."""
        if self.sequence_length == 1 and self.chunk_size == 1:
            return None
        return list(range(1 - self.sequence_length, self.chunk_size))

    @property
    def reward_delta_indices(self) -> None:
        return None
