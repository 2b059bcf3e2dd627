"""One visual + motor framework for the four policies (``vaegan_mdn``, ``tfa``, ``asor_ia``, ``asor_ea``).

Seed 001 (Abolghasemi's dissertation) builds its three policies on Rahmatizadeh et al.'s "[56]"
architecture (chapter 2): a VAE-GAN visual network whose latent z feeds an LSTM-MDN motor network.
:class:`VaeGanMdnBaseConfig` holds the fields they share and :class:`VaeGanMdnFramework` the training
and inference they share; each policy type only says what its visual network sees and
reconstructs (:meth:`VaeGanMdnFramework.visual_pass`) and how it encodes a frame (``encode``).

Two optimisers under unmodified ``lerobot-train``
-------------------------------------------------
lerobot builds ONE optimizer, from ``get_optim_params()``, and calls ``backward`` on the loss that
``forward`` returns. Here ``get_optim_params()`` returns everything *except* the discriminator D
(encoder, generator, motor network, attention): they minimise L_G. The policy owns a private Adam
for D (``discriminator_lr``, created at the first training ``forward``), and every training
``forward`` first takes one D step on L_D = L_real + L_fake + L_noise (eqs 4.2-4.4 / 5.1-5.3) with
the generator's images detached, then builds L_G with D's parameters frozen (:func:`frozen`), so
lerobot's backward, gradient clipping and optimizer step never touch D. One lerobot step is thus
one D step followed by one G/E/motor step (the authors alternate the same way). D's Adam moments are
not in lerobot's checkpoints: a resumed run restarts them (D's weights are in ``model.safetensors``).

Data per training sample
------------------------
``sequence_length`` S consecutive frames (``observation_delta_indices``): the motor network's LSTM is
unrolled over them from a zero state and the MDN NLL (eq 4.9) is taken on each frame's ``action``
(the next joint command), masked by ``action_is_pad``. Every visual loss uses all S frames. At
inference the LSTM state is carried from step to step and reset every ``memory_reset_every`` steps
(the authors reset it every 60 steps on the robot, §3.3); the action is the mean of the most
probable MDN component (§3.3) and the latent is the encoder's mean mu_z.

The task (every type): the target object's catalog class id, parsed from the ``task`` sentence against
the detected scene (``task_codes``). Inference needs only the camera ``camera_key``,
``observation.state``, ``observation.objects`` and ``task``; ASOR's augmented streams are training-only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
import torch.nn.functional as F
from lerobot.configs import FeatureType, NormalizationMode, PreTrainedConfig
from lerobot.optim import AdamConfig
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION, OBS_STATE

from .losses import class_loss, fake_labels, frozen, kl_to_standard_normal, mdn_mode, mdn_nll, sample_latent
from .networks import ConvEncoder, Discriminator, Generator, MotorMDN
from .task_codes import N_CLASSES, N_COLOURS, N_SHAPES, object_labels, target_class_ids, task_one_hot

OBS_OBJECTS = "observation.objects"


@dataclass
class VaeGanMdnBaseConfig(PreTrainedConfig):
    """Fields shared by the four VAE-GAN + LSTM-MDN policies (not a policy type itself).

    Sizes: the authors use 128x128 frames, d_z = 64 and a density-8 conv tower (widths
    128-256-512-1024, §3.3); on our 2-core CPU budget we keep d_z = 64 and the 4-level tower but
    default to widths 16-32-64-64 (~1/16 of theirs) on 64x64 frames; any H, W divisible by 16 works.
    """

    n_obs_steps: int = 1
    """One observation per inference step (the LSTM carries the history)."""
    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.IDENTITY,
            "STATE": NormalizationMode.MIN_MAX,
            "ACTION": NormalizationMode.MIN_MAX,
        }
    )
    """Images stay in [0, 1] (the generator's sigmoid range); state and action min-max to [-1, 1]
    with one shared range (``processor_vaegan_mdn``). Only ``observation.state`` among the
    observations is normalised; the detection rows stay raw."""
    camera_key: str = "observation.images.top"
    """The camera the policy sees (the lang_tabletop env's ``top``)."""

    # Visual network.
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
    motor_uses_state: bool = True
    """Feed ``observation.state`` to the motor network besides [z ; task]. The AL5D had no
    proprioception; our sim gives the joints, so we use them (set False for the authors' input)."""
    residual_action: bool = True
    """Our addition (not the authors'): the MDN means are offsets from the current normalised state,
    i.e. the motor network predicts the next command's change. State and action share one min-max
    range (``processor_vaegan_mdn``), so state + offset is the next command exactly. With absolute
    means a 400-step CPU run drifted 0.105 rad/step off the demos while "repeat the state" is 0.024
    off (RESULTS.md). Needs the state's first dims to be the action's joints (true in lang_tabletop)."""
    sequence_length: int = 4
    """S frames per training sample over which the LSTM is unrolled (the authors' sequence 4)."""
    memory_reset_every: int = 60
    """Inference: reset the LSTM state every this many steps (authors 60)."""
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
    discriminator_lr: float = 1e-4
    """Learning rate of the discriminator's private Adam (stepped inside ``forward``)."""

    def __post_init__(self):
        super().__post_init__()
        if self.sequence_length < 1 or self.memory_reset_every < 1:
            raise ValueError("sequence_length and memory_reset_every must be >= 1")
        if self.n_obs_steps != 1:
            raise ValueError(f"the VAE-GAN family reads one observation per step, got n_obs_steps={self.n_obs_steps}")

    @property
    def training_streams(self) -> tuple[str, ...]:
        """Suffixes of the extra camera streams (``<camera_key><suffix>``) that training needs."""
        return ()

    def stream_key(self, suffix: str) -> str:
        return f"{self.camera_key}{suffix}"

    def get_optimizer_preset(self) -> AdamConfig:
        return AdamConfig(lr=self.optimizer_lr, betas=self.optimizer_betas, weight_decay=self.optimizer_weight_decay,
                          grad_clip_norm=self.optimizer_grad_clip_norm)

    def get_scheduler_preset(self) -> None:
        return None

    def validate_features(self) -> None:
        missing = [k for k in (self.camera_key, OBS_STATE, OBS_OBJECTS) if k not in self.input_features]
        if missing:
            raise ValueError(f"{self.type} needs the inputs {missing}; got {sorted(self.input_features)}")
        camera = self.input_features[self.camera_key]
        if camera.type != FeatureType.VISUAL or len(camera.shape) != 3 or camera.shape[1] % 16 or camera.shape[2] % 16:
            raise ValueError(f"{self.camera_key} must be a (C, H, W) image with H, W divisible by 16, got {camera.shape}")
        for key in map(self.stream_key, self.training_streams):
            if key not in self.input_features or self.input_features[key].shape != camera.shape:
                raise ValueError(f"{self.type} trains on {key} with the shape of {self.camera_key} {camera.shape} "
                                 "(made by `lerobot-lang augment asor`); it is missing or shaped differently")
        if self.action_feature is None:
            raise ValueError(f"{self.type} needs an {ACTION!r} output feature")
        if self.residual_action and self.state_dim < self.action_dim:
            raise ValueError(f"residual_action needs observation.state ({self.state_dim}) to hold the "
                             f"{self.action_dim} action joints; set --policy.residual_action=false")

    @property
    def image_shape(self) -> tuple[int, int, int]:
        return tuple(self.input_features[self.camera_key].shape)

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
        return self.observation_delta_indices

    @property
    def reward_delta_indices(self) -> None:
        return None


@dataclass
class VisualPass:
    """What one type's visual network produced for a batch of frames (all (N, ...) with N = B*S)."""

    motor_latents: list[torch.Tensor]
    """z of each stream whose frames carry the demo's actions (the MDN loss is averaged over them)."""
    real_images: list[torch.Tensor]
    """Real single-target images D must classify as the target (eqs 4.2 / 5.1)."""
    adversarial_pairs: list[tuple[torch.Tensor, torch.Tensor]]
    """(generated, target) pairs: L_rec, L_fea, L_GD, and fakes for D (eqs 4.3, 4.5, 4.6, 5.5, 5.6)."""
    prior: torch.Tensor
    """L_prior, averaged over the encoded streams."""
    reconstruction_pairs: list[tuple[torch.Tensor, torch.Tensor]] = field(default_factory=list)
    """(generated, target) pairs with an MSE term only (ASOR-EA's masked frame M')."""
    extra_losses: dict[str, torch.Tensor] = field(default_factory=dict)
    """Type-specific terms, already weighted (attention L1 / classification / similarity)."""


class VaeGanMdnFramework(PreTrainedPolicy):
    """Shared body of the four policies; subclasses define ``visual_pass`` (and may override ``encode``)."""

    config_class = VaeGanMdnBaseConfig
    name = "vaegan_family"
    encoder_uses_task = False
    """E(x, I_c) (TFA, ASOR-IA) instead of E(x) ([56], ASOR-EA's E(M))."""
    n_generated_images = 1
    """G's outputs: 1 (the frame) or 2 (the frame and the masked frame)."""

    def __init__(self, config: VaeGanMdnBaseConfig, dataset_stats: dict | None = None, dataset_meta=None, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.config = config
        shape, widths, dz = config.image_shape, config.widths, config.latent_dim
        self.encoder = ConvEncoder(shape, widths, dz, N_CLASSES if self.encoder_uses_task else 0, config.task_channels)
        self.generator = Generator(shape, widths, dz, self.n_generated_images)
        self.discriminator = Discriminator(shape, widths, N_SHAPES, N_COLOURS)
        motor_inputs = dz + N_CLASSES + (config.state_dim if config.motor_uses_state else 0)
        self.motor = MotorMDN(motor_inputs, config.motor_hidden, config.mdn_components, config.action_dim)
        self._discriminator_optimizer: torch.optim.Optimizer | None = None
        self.reset()

    # ------------------------------------------------------------------ type hooks

    def encode(self, image: torch.Tensor, task: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(mu_z, log_sigma_z) of a frame."""
        return self.encoder(image, task if self.encoder_uses_task else None)

    def visual_pass(self, frames: dict[str, torch.Tensor], task: torch.Tensor, class_ids: torch.Tensor,
                    labels: tuple[torch.Tensor, torch.Tensor], objects: torch.Tensor) -> VisualPass:
        raise NotImplementedError

    # ------------------------------------------------------------------ lerobot API

    def get_optim_params(self) -> list[torch.nn.Parameter]:
        """Everything but D (D has its own optimizer, see the module docstring)."""
        return [p for name, p in self.named_parameters() if not name.startswith("discriminator.")]

    def reset(self):
        self._memory = None
        self._steps = 0
        self._episode_sentences: list[str | None] | None = None
        self._episode_targets: list[int] = []

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict, **kwargs) -> torch.Tensor:
        """(B, 1, A): one normalised next command from the current frame, state and task."""
        task = self._inference_task(batch)
        if self._steps % self.config.memory_reset_every == 0:
            self._memory = None
        mu, _ = self.encode(batch[self.config.camera_key], task)
        inputs = self._motor_inputs(mu[:, None], task, batch[OBS_STATE][:, None])
        logit_pi, means, _, self._memory = self.motor(inputs, self._memory)
        self._steps += 1
        return mdn_mode(logit_pi, self._command_means(means, batch[OBS_STATE][:, None]))

    def select_action(self, batch: dict, **kwargs) -> torch.Tensor:
        return self.predict_action_chunk(batch)[:, 0]

    def forward(self, batch: dict, reduction: str = "mean") -> tuple[torch.Tensor, dict]:
        if reduction != "mean":
            raise NotImplementedError(f"{self.name} has batch-level GAN losses: no per-sample loss for "
                                      "--sample_weighting (reduction='none')")
        class_ids, task = self._task(batch)
        steps = self._sequence_length(batch)
        frame_task = task.repeat_interleave(steps, 0)
        frame_ids = class_ids.repeat_interleave(steps, 0)
        labels = object_labels(frame_ids)
        objects = batch[OBS_OBJECTS].reshape(-1, *batch[OBS_OBJECTS].shape[-2:])
        keys = [self.config.camera_key, *map(self.config.stream_key, self.config.training_streams)]
        frames = {key: batch[key].reshape(-1, *self.config.image_shape) for key in keys}
        visual = self.visual_pass(frames, frame_task, frame_ids, labels, objects)

        metrics = {}
        if self.training and torch.is_grad_enabled():
            metrics["discriminator_loss"] = self._discriminator_step(visual, labels)
        with frozen(self.discriminator):
            adversarial, feature_matching = self._generator_terms(visual, labels)
        pairs = visual.adversarial_pairs + visual.reconstruction_pairs
        reconstruction = torch.stack([F.mse_loss(generated, target) for generated, target in pairs]).mean()
        motor = self._motor_loss(visual.motor_latents, task, batch, steps)
        c = self.config
        terms = {
            "adversarial": c.adversarial_weight * adversarial,
            "feature_matching": c.feature_matching_weight * feature_matching,
            "reconstruction": c.reconstruction_weight * reconstruction,
            "prior": c.prior_weight * visual.prior,
            "motor": c.motor_weight * motor,
            **visual.extra_losses,
        }
        loss = torch.stack(list(terms.values())).sum()
        metrics.update({name: value.item() for name, value in terms.items()})
        metrics["motor_nll"] = motor.item()
        return loss, metrics

    # ------------------------------------------------------------------ pieces

    def _task(self, batch: dict) -> tuple[torch.Tensor, torch.Tensor]:
        """(class ids (B,), one-hot (B, 23)) of each sample's target, from the window's detections."""
        class_ids = target_class_ids(self._sentences(batch), batch[OBS_OBJECTS])
        return class_ids, task_one_hot(class_ids)

    def _inference_task(self, batch: dict) -> torch.Tensor:
        """One-hot of each env's target, resolved when its sentence changes and kept for the episode
        (the target's detection row vanishes while it is hidden, e.g. under the gripper)."""
        sentences = self._sentences(batch)
        objects = batch[OBS_OBJECTS]
        objects = objects[None] if objects.ndim == 2 else objects  # lerobot does not batch a single (N, 5) table
        if self._episode_sentences is None or len(self._episode_sentences) != len(sentences):
            self._episode_sentences, self._episode_targets = [None] * len(sentences), [0] * len(sentences)
        for i, sentence in enumerate(sentences):
            if sentence != self._episode_sentences[i]:
                self._episode_targets[i] = int(target_class_ids([sentence], objects[i : i + 1])[0])
                self._episode_sentences[i] = sentence
        return task_one_hot(torch.tensor(self._episode_targets, device=objects.device))

    @staticmethod
    def _sentences(batch: dict) -> list[str]:
        tasks = batch["task"]
        return [tasks] if isinstance(tasks, str) else list(tasks)

    def _sequence_length(self, batch: dict) -> int:
        return batch[self.config.camera_key].shape[1] if batch[self.config.camera_key].ndim == 5 else 1

    def _motor_inputs(self, z: torch.Tensor, task: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        """[z ; task one-hot (; state)] per time step: (B, T, .)."""
        parts = [z, task[:, None].expand(-1, z.shape[1], -1)]
        if self.config.motor_uses_state:
            parts.append(state)
        return torch.cat(parts, dim=-1)

    def _command_means(self, means: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        """(B, T, K, A) MDN means of the next command: offsets + state when ``residual_action``."""
        if not self.config.residual_action:
            return means
        return means + state[..., None, : means.shape[-1]]

    def _motor_loss(self, latents: list[torch.Tensor], task: torch.Tensor, batch: dict, steps: int) -> torch.Tensor:
        """Mean MDN NLL (eq 4.9) of the next commands over the unpadded frames of each motor stream."""
        batch_size = task.shape[0]
        state = batch[OBS_STATE].reshape(batch_size, steps, -1)
        action = batch[ACTION].reshape(batch_size, steps, -1)
        pad = batch.get(f"{ACTION}_is_pad")
        valid = torch.ones(batch_size, steps, device=action.device) if pad is None else (~pad).float().reshape(batch_size, steps)
        losses = []
        for z in latents:
            logit_pi, means, sigma, _ = self.motor(self._motor_inputs(z.reshape(batch_size, steps, -1), task, state))
            nll = mdn_nll(logit_pi, self._command_means(means, state), sigma, action)
            losses.append((nll * valid).sum() / valid.sum().clamp(min=1))
        return torch.stack(losses).mean()

    def _discriminator_optimizer_for_training(self) -> torch.optim.Optimizer:
        if self._discriminator_optimizer is None:
            self._discriminator_optimizer = torch.optim.Adam(
                self.discriminator.parameters(), lr=self.config.discriminator_lr, betas=self.config.optimizer_betas,
                weight_decay=self.config.optimizer_weight_decay)
        return self._discriminator_optimizer

    def _discriminator_step(self, visual: VisualPass, labels: tuple[torch.Tensor, torch.Tensor]) -> float:
        """One Adam step of D on L_real + L_fake + L_noise (eqs 4.2-4.4 / 5.1-5.3); returns L_D."""
        optimizer = self._discriminator_optimizer_for_training()
        self.discriminator.requires_grad_(True)
        optimizer.zero_grad(set_to_none=True)
        real = torch.cat(visual.real_images)
        fake = torch.cat([generated for generated, _ in visual.adversarial_pairs]).detach()
        noise = self._generate_from_noise(labels[0].shape[0], real.device)
        real_labels = tuple((label + 1).repeat(len(visual.real_images)) for label in labels)
        loss_real = class_loss(self.discriminator(real)[:2], real_labels)
        loss_fake = class_loss(self.discriminator(fake)[:2], fake_labels(fake.shape[0], fake.device))
        loss_noise = class_loss(self.discriminator(noise)[:2], fake_labels(noise.shape[0], noise.device))
        loss = loss_real + loss_fake + loss_noise
        loss.backward()
        optimizer.step()
        optimizer.zero_grad(set_to_none=True)
        return loss.item()

    @torch.no_grad()
    def _generate_from_noise(self, n: int, device) -> torch.Tensor:
        """G(z ~ N(0, I)) for L_noise (eq 4.4), with G's BatchNorm in eval mode so that noise
        batches do not move the running statistics that encoded frames are decoded with."""
        was_training = self.generator.training
        self.generator.eval()
        noise = torch.cat(self.generator(torch.randn(n, self.config.latent_dim, device=device)))
        self.generator.train(was_training)
        return noise

    def _generator_terms(self, visual: VisualPass, labels: tuple[torch.Tensor, torch.Tensor]):
        """(L_GD, L_fea): D must see the target in G's images, with real images' features (eqs 4.5, 4.6)."""
        generated = torch.cat([g for g, _ in visual.adversarial_pairs])
        targets = torch.cat([t for _, t in visual.adversarial_pairs])
        shape_logits, colour_logits, fake_features = self.discriminator(generated)
        real_features = self.discriminator(targets)[2].detach()
        real_labels = tuple((label + 1).repeat(len(visual.adversarial_pairs)) for label in labels)
        return class_loss((shape_logits, colour_logits), real_labels), F.mse_loss(fake_features, real_features)


def sample_and_prior(mu: torch.Tensor, log_sigma: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(z sample, KL prior term) of one encoded stream."""
    return sample_latent(mu, log_sigma), kl_to_standard_normal(mu, log_sigma)
