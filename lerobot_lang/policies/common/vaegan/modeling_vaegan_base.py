"""The training and inference body of the VAE-GAN family (``vaegan_mdn``, ``tfa``, ``asor_ia``, ``asor_ea``).

Seed 001 (Abolghasemi's dissertation) builds its three policies on Rahmatizadeh et al.'s "[56]"
architecture (chapter 2): a VAE-GAN visual network whose latent z feeds an LSTM-MDN motor network.
:class:`~.configuration_vaegan_base.VaeGanMdnBaseConfig` holds the fields they share and
:class:`VaeGanMdnFramework` the training and inference they share (networks: :mod:`.networks`,
losses: :mod:`.losses`, the task: :mod:`.task_codes`); each policy type only says what its visual
network sees and reconstructs (:meth:`VaeGanMdnFramework.visual_pass`) and how it encodes a frame
(``encode``).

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

Under ``accelerate launch`` (DDP) D is left out of DDP (``_ddp_params_and_buffers_to_ignore``): its
backward inside ``forward`` would otherwise fire DDP's hooks outside lerobot's backward (torch then
stops with "gradient which is undefined, but still allreduced by DDP reducer"). D keeps itself the
same in every process instead: the first D step copies it from the main process, and each step
averages its gradients over the processes (:func:`average_across_processes`).

Data per training sample
------------------------
``sequence_length`` S consecutive frames (``observation_delta_indices``): the motor network's LSTM is
unrolled over them from a zero state and the MDN NLL (eq 4.9) is taken on each frame's ``action``
(the next joint command), masked by ``action_is_pad``. Every visual loss uses all S frames, or the
window's last ``visual_loss_frames`` (:class:`VisualRows`; the motor streams are still encoded on all S). At
inference the LSTM state is carried from step to step and reset every ``memory_reset_every`` steps
(the authors reset it every 60 steps on the robot, §3.3); the action is the mean of the most
probable MDN component (§3.3) and the latent is the encoder's mean mu_z.

The task (every type, ``task_codes``): with ``task_code="parse"`` (our sim) the target object's
catalog class id, parsed from the ``task`` sentence against the detected scene; with
``task_code="task_index"`` (any LeRobot dataset) the sentence's index in the training dataset's task
table. The discriminator's (shape, colour) labels follow (``config.target_labels``): the catalog
class, ``observation.asor_target`` (ASOR types without detections) or the task index. Inference needs
only the camera ``camera_key``, ``observation.state``, ``task`` and, for "parse",
``observation.objects``; ASOR's augmented streams and ``observation.asor_target`` are training-only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import torch
import torch.nn.functional as F
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_lang.policies.common.chunks import ChunkExecutor
from lerobot_lang.policies.common.constants import OBJECT_ROW_DIM, OBS_OBJECTS
from lerobot_lang.policies.common.features import ASOR_TARGET
from lerobot_lang.sidecar import asor_path, read_asor

from .configuration_vaegan_base import VaeGanMdnBaseConfig
from .losses import (
    class_loss,
    fake_labels,
    frozen,
    kl_to_standard_normal,
    mdn_mixture_mean,
    mdn_mode,
    mdn_nll,
    sample_latent,
)
from .networks import ConvEncoder, Discriminator, Generator, MotorMDN, TaskAttention
from .task_codes import TaskVocabulary, object_labels, target_class_ids, task_one_hot


@dataclass(frozen=True)
class VisualRows:
    """The frames of a batch of ``windows`` x ``steps`` frames (rows ordered window by window) that
    carry the visual losses: each window's last ``keep`` (all when ``keep`` is None).

    Called on a tensor of ``windows * steps`` rows it returns those rows; a tensor that has only them
    already (a stream the framework encoded on them alone) is returned as it is.
    """

    windows: int
    steps: int
    keep: int | None = None

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        if self.keep is None or self.keep >= self.steps or x.shape[0] != self.windows * self.steps:
            return x
        return x.unflatten(0, (self.windows, self.steps))[:, self.steps - self.keep:].flatten(0, 1)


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
    motor_streams: tuple[str, ...] = ("",)
    """Stream suffixes whose latents feed the motor network (encoded on every frame of a window);
    the other training streams are encoded on the :class:`VisualRows` only."""

    def __init__(self, config: VaeGanMdnBaseConfig, dataset_stats: dict | None = None, dataset_meta=None, **kwargs):
        super().__init__(config)
        config.validate_features()
        resolve_from_dataset(config, dataset_meta)
        self.config = config
        self.vocabulary = TaskVocabulary(config.task_vocabulary) if config.task_code == "task_index" else None
        shape, widths, dz = config.image_shape, config.widths, config.latent_dim
        task_dim = config.task_dim
        if config.motor_keypoints_film and not (config.motor_keypoints and self.encoder_uses_task):
            raise ValueError(f"motor_keypoints_film needs motor_keypoints > 0 and a task-conditioned encoder; "
                             f"{self.name} has motor_keypoints={config.motor_keypoints} and "
                             f"{'a' if self.encoder_uses_task else 'no'} task input to its encoder")
        self.encoder = ConvEncoder(shape, widths, dz, task_dim if self.encoder_uses_task else 0, config.task_channels,
                                   config.motor_keypoints, config.motor_keypoints_film)
        self.generator = Generator(shape, widths, dz, self.n_generated_images)
        self.discriminator = Discriminator(shape, widths, *config.label_sizes)
        motor_inputs = dz + 2 * config.motor_keypoints + task_dim + (config.state_dim if config.motor_uses_state else 0)
        # with action chunks each MDN component is a Gaussian over the whole chunk (chunk_size x action_dim)
        self.motor = MotorMDN(motor_inputs, config.motor_hidden, config.mdn_components,
                              config.action_dim * config.chunk_size, diagonal=config.mdn_sigma == "diagonal")
        self.register_buffer("residual_mask", torch.tensor(config.residual_mask(config.action_dim)), persistent=False)
        self._discriminator_optimizer: torch.optim.Optimizer | None = None
        # DDP wraps the policy under accelerate; D synchronises itself (see the module docstring)
        self._ddp_params_and_buffers_to_ignore = [
            f"discriminator.{name}" for name, _ in (*self.discriminator.named_parameters(), *self.discriminator.named_buffers())
        ]
        self.reset()

    # ------------------------------------------------------------------ type hooks

    def encode(self, image: torch.Tensor, task: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(mu_z, log_sigma_z, keypoints) of a frame (keypoints: (N, 2 * ``motor_keypoints``))."""
        return self.encoder(image, task if self.encoder_uses_task else None)

    def visual_pass(self, frames: dict[str, torch.Tensor], task: torch.Tensor, class_ids: torch.Tensor,
                    labels: tuple[torch.Tensor, torch.Tensor], objects: torch.Tensor, rows: VisualRows) -> VisualPass:
        """Every tensor argument has one row per frame of the batch's windows, but the streams not in
        ``motor_streams`` have only ``rows``' frames; the returned images and pairs must have
        ``rows``' frames (``rows(x)`` selects them)."""
        raise NotImplementedError

    # ------------------------------------------------------------------ lerobot API

    def get_optim_params(self) -> list[torch.nn.Parameter]:
        """Everything but D (D has its own optimizer, see the module docstring)."""
        return [p for name, p in self.named_parameters() if not name.startswith("discriminator.")]

    def reset(self):
        self._memory = None
        self._window: tuple[torch.Tensor, torch.Tensor] | None = None  # (z, state) of the last S frames
        self._steps = 0
        c = self.config
        self._executor = ChunkExecutor(c.chunk_size, c.n_action_steps, c.temporal_ensemble_coeff)
        self._episode_sentences: list[str | None] | None = None
        self._episode_targets: list[int] = []

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict, **kwargs) -> torch.Tensor:
        """(B, chunk_size, A): the next normalised commands from the current frame, state and task."""
        task = self._inference_task(batch)
        mu, _, keypoints = self.encode(self._network_frames(batch[self.config.camera_key]), task)
        z, state = torch.cat([mu, keypoints], dim=-1)[:, None], batch[OBS_STATE][:, None]
        if self.config.inference_memory == "window":
            z, state = self._windowed(z, state)
            memory = None
        else:
            memory = None if self._steps % self.config.memory_reset_every == 0 else self._memory
        logit_pi, means, _, self._memory = self.motor(self._motor_inputs(z, task, state), memory)
        self._steps += 1
        readout = mdn_mode if self.config.mdn_readout == "mode" else mdn_mixture_mean
        commands = readout(logit_pi[:, -1], self._command_means(means[:, -1:], state[:, -1:])[:, 0])
        return commands.unflatten(-1, (self.config.chunk_size, self.config.action_dim))

    def _windowed(self, z: torch.Tensor, state: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The last ``sequence_length`` frames' (z, state) (B, S, .) with this step's (B, 1, .) last;
        before the S-th step the episode's first frame fills the front, as lerobot pads a window."""
        if self._window is None:
            length = self.config.sequence_length
            self._window = (z.expand(-1, length, -1), state.expand(-1, length, -1))
        else:
            self._window = tuple(torch.cat([held[:, 1:], new], dim=1) for held, new in zip(self._window, (z, state), strict=True))
        return self._window

    def select_action(self, batch: dict, **kwargs) -> torch.Tensor:
        """(B, A): this step's command; the LSTM reads every frame, and with ``chunk_size`` > 1 the command
        is the current chunk's next one (a new chunk every ``n_action_steps``, or ACT's ensemble of them)."""
        return self._executor.next_command(self.predict_action_chunk(batch))

    def forward(self, batch: dict, reduction: str = "mean") -> tuple[torch.Tensor, dict]:
        if reduction != "mean":
            raise NotImplementedError(f"{self.name} has batch-level GAN losses: no per-sample loss for "
                                      "--sample_weighting (reduction='none')")
        batch = self._resolvable_windows(batch)
        class_ids, task = self._task(batch)
        steps = self._sequence_length(batch)
        frame_task = task.repeat_interleave(steps, 0)
        frame_ids = class_ids.repeat_interleave(steps, 0)
        labels = self._labels(batch, frame_ids)
        objects = None  # the detection rows: only the parsed task and TFA's box teacher read them
        if self.config.task_code == "parse":
            objects = batch[OBS_OBJECTS].reshape(-1, batch[OBS_OBJECTS].shape[-1] // OBJECT_ROW_DIM, OBJECT_ROW_DIM)
        rows = VisualRows(task.shape[0], steps, self.config.visual_loss_frames)
        motor_keys = set(map(self.config.stream_key, self.motor_streams))
        keys = [self.config.camera_key, *map(self.config.stream_key, self.config.training_streams)]
        frames = {key: self._network_frames(batch[key]) for key in keys}
        frames = {key: value if key in motor_keys else rows(value) for key, value in frames.items()}
        visual = self.visual_pass(frames, frame_task, frame_ids, labels, objects, rows)
        visual_labels = tuple(rows(label) for label in labels)

        metrics = {}
        if self.training and torch.is_grad_enabled():
            metrics["discriminator_loss"] = self._discriminator_step(visual, visual_labels)
        with frozen(self.discriminator):
            adversarial, feature_matching = self._generator_terms(visual, visual_labels)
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
        """(codes (B,), one-hot (B, task_dim)) of each sample: "parse", the target's class id (1..23)
        from the window's detections; "task_index", the sentence's index in the task table."""
        if self.vocabulary is not None:
            codes = self.vocabulary.indices(self._sentences(batch), device=batch[OBS_STATE].device)
            return codes, F.one_hot(codes, len(self.vocabulary)).float()
        class_ids = target_class_ids(self._sentences(batch), batch[OBS_OBJECTS].unflatten(-1, (-1, OBJECT_ROW_DIM)))
        return class_ids, task_one_hot(class_ids)

    def _resolvable_windows(self, batch: dict) -> dict:
        """The batch with each window whose target cannot be parsed from its own detections (hidden in
        every frame, e.g. knocked off the table in a DAgger rollout, and the sentence ambiguous against
        the catalog: "the stein" among three cups) replaced by a window of the batch that can; the
        episode-level resolution inference uses is not in a training sample. Raises when none can."""
        if self.vocabulary is not None:
            return batch
        sentences = self._sentences(batch)
        objects = batch[OBS_OBJECTS].unflatten(-1, (-1, OBJECT_ROW_DIM))
        ids = target_class_ids(sentences, objects, unresolved=0)
        if bool((ids > 0).all()):
            return batch
        valid = torch.nonzero(ids > 0).flatten()
        if len(valid) == 0:
            target_class_ids(sentences[:1], objects[:1])  # raises with the first window's reason
        source = torch.where(ids > 0, torch.arange(len(ids), device=ids.device), valid[0])
        size = len(sentences)
        return {key: (value[source] if isinstance(value, torch.Tensor) and value.ndim and value.shape[0] == size
                      else [value[i] for i in source.tolist()] if isinstance(value, list) and len(value) == size
                      else value) for key, value in batch.items()}

    def _inference_task(self, batch: dict) -> torch.Tensor:
        """One-hot of each env's target, resolved when its sentence changes and kept for the episode
        (the target's detection row vanishes while it is hidden, e.g. under the gripper)."""
        sentences = self._sentences(batch)
        if self.vocabulary is not None:  # the instruction alone: nothing to keep per episode
            return self.vocabulary.one_hot(sentences, device=batch[OBS_STATE].device)
        objects = batch[OBS_OBJECTS].reshape(len(sentences), -1, OBJECT_ROW_DIM)  # (B, 30), or one unbatched (30,)
        if self._episode_sentences is None or len(self._episode_sentences) != len(sentences):
            self._episode_sentences, self._episode_targets = [None] * len(sentences), [0] * len(sentences)
        for i, sentence in enumerate(sentences):
            if sentence != self._episode_sentences[i]:
                self._episode_targets[i] = int(target_class_ids([sentence], objects[i : i + 1])[0])
                self._episode_sentences[i] = sentence
        return task_one_hot(torch.tensor(self._episode_targets, device=objects.device))

    def _labels(self, batch: dict, frame_codes: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(shape, colour) labels of each frame's target (N = B*S), from ``config.target_labels``."""
        source = self.config.target_labels
        if source == "catalog":
            return object_labels(frame_codes)
        if source == "asor_target":
            target = batch[ASOR_TARGET].reshape(-1, 2).long().to(frame_codes.device)
            return target[:, 0], target[:, 1]
        return frame_codes, torch.zeros_like(frame_codes)

    @staticmethod
    def _sentences(batch: dict) -> list[str]:
        tasks = batch["task"]
        return [tasks] if isinstance(tasks, str) else list(tasks)

    def _network_frames(self, images: torch.Tensor) -> torch.Tensor:
        """(N, C, H, W) frames as the networks take them: every leading axis flattened, resized to
        ``config.image_shape`` where the dataset's frames differ."""
        images = images.reshape(-1, *images.shape[-3:])
        size = self.config.image_shape[1:]
        if tuple(images.shape[-2:]) != size:
            images = F.interpolate(images, size=size, mode="bilinear", align_corners=False)
        return images

    def _sequence_length(self, batch: dict) -> int:
        return batch[self.config.camera_key].shape[1] if batch[self.config.camera_key].ndim == 5 else 1

    def _motor_inputs(self, z: torch.Tensor, task: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        """[z ; task one-hot (; state)] per time step: (B, T, .)."""
        parts = [z, task[:, None].expand(-1, z.shape[1], -1)]
        if self.config.motor_uses_state:
            parts.append(state)
        return torch.cat(parts, dim=-1)

    def _command_means(self, means: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        """(B, T, K, chunk_size * A) MDN means of the next commands: offsets + state when ``residual_action``."""
        if not self.config.residual_action:
            return means
        chunked = means.unflatten(-1, (self.config.chunk_size, self.config.action_dim))
        joints = state[..., None, None, : self.config.action_dim] * self.residual_mask  # excluded joints stay absolute
        return (chunked + joints).flatten(-2)

    def _motor_loss(self, latents: list[torch.Tensor], task: torch.Tensor, batch: dict, steps: int) -> torch.Tensor:
        """Mean MDN NLL (eq 4.9) of the next commands over the unpadded frames of each motor stream."""
        batch_size, chunk = task.shape[0], self.config.chunk_size
        state = batch[OBS_STATE].reshape(batch_size, steps, -1)
        action = batch[ACTION].reshape(batch_size, steps + chunk - 1, -1)
        pad = batch.get(f"{ACTION}_is_pad")
        pad = torch.zeros(action.shape[:2], dtype=torch.bool, device=action.device) if pad is None else \
            pad.reshape(batch_size, steps + chunk - 1)
        # frame k's target is its chunk, commands k .. k + chunk - 1 of lerobot's action window
        targets = torch.stack([action[:, k : k + chunk].flatten(1) for k in range(steps)], dim=1)
        dims_valid = torch.stack([(~pad[:, k : k + chunk]).repeat_interleave(action.shape[-1], 1) for k in range(steps)], 1)
        valid = (~pad[:, :steps]).float()  # frames inside the episode carry the loss
        losses = []
        for z in latents:
            logit_pi, means, sigma, _ = self.motor(self._motor_inputs(z.reshape(batch_size, steps, -1), task, state))
            nll = mdn_nll(logit_pi, self._command_means(means, state), sigma, targets, dims_valid)
            losses.append((nll * valid).sum() / valid.sum().clamp(min=1))
        return torch.stack(losses).mean()

    def _discriminator_optimizer_for_training(self) -> torch.optim.Optimizer:
        if self._discriminator_optimizer is None:
            copy_from_main_process([*self.discriminator.parameters(), *self.discriminator.buffers()])
            self._discriminator_optimizer = torch.optim.Adam(
                self.discriminator.parameters(), lr=self.config.discriminator_lr, betas=self.config.optimizer_betas,
                weight_decay=self.config.optimizer_weight_decay, fused=self.config.optimizer_fused)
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
        average_across_processes(self.discriminator.parameters())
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


class EncodedStream(NamedTuple):
    """One stream's latents: ``z`` sampled (G decodes it), ``motor`` what the motor network reads
    (``config.motor_latent``: the same sample, or the mean mu_z; then the encoder's keypoints, if any)
    and the KL prior term."""

    z: torch.Tensor
    motor: torch.Tensor
    prior: torch.Tensor


def sample_and_prior(mu: torch.Tensor, log_sigma: torch.Tensor, keypoints: torch.Tensor,
                     motor_latent: str = "sample") -> EncodedStream:
    """The sampled z, the motor network's input of the frame and the KL prior term of one encoded stream."""
    z = sample_latent(mu, log_sigma)
    motor = torch.cat([z if motor_latent == "sample" else mu, keypoints], dim=-1)
    return EncodedStream(z, motor, kl_to_standard_normal(mu, log_sigma))


def in_one_pass(network, *streams: list[torch.Tensor]) -> list[tuple[torch.Tensor, ...]]:
    """``network``'s outputs for each stream, from ONE call on the streams' concatenated inputs
    (``streams[k][i]`` is stream i's k-th argument), split back per stream: one call per layer instead of
    one per stream (issue 15: the ASOR types' step 13-15 % faster, RESULTS.md). BatchNorm thus normalises
    over every stream's frames at once, as it does over the frames of one stream."""
    sizes = [len(x) for x in streams[0]]
    outputs = network(*(torch.cat(argument) for argument in streams))
    outputs = outputs if isinstance(outputs, (tuple, list)) else (outputs,)
    return list(zip(*(output.split(sizes) for output in outputs), strict=True))


def make_task_attention(config: VaeGanMdnBaseConfig) -> TaskAttention:
    """ASOR-EA's task attention (eqs 5.8-5.10), also TFA's learned teacher, sized by ``config.attention_*``."""
    return TaskAttention(config.image_shape[0], config.attention_widths, config.task_dim, config.attention_dim,
                         config.attention_grid, config.attention_threshold, *config.label_sizes)


def resolve_from_dataset(config: VaeGanMdnBaseConfig, dataset_meta) -> None:
    """Fill what a policy built from a dataset reads from it (saved in config.json with the config):
    the task table for ``task_code="task_index"`` and the label sizes of ``observation.asor_target``."""
    if dataset_meta is None:
        return
    if config.task_code == "task_index" and not config.task_vocabulary:
        config.task_vocabulary = [str(t) for t in dataset_meta.tasks.sort_values("task_index").index]
    if config.target_labels == "asor_target" and not config.target_label_sizes:
        config.target_label_sizes = asor_label_sizes(dataset_meta)


def asor_label_sizes(dataset_meta) -> list[int]:
    """(object labels, colour labels) of ``observation.asor_target``: the feature's largest values + 1
    (lerobot's stats), or the label lists ``augment asor-clutter`` recorded when they are longer."""
    largest = torch.as_tensor(dataset_meta.stats[ASOR_TARGET]["max"]).reshape(-1)
    sizes = [int(largest[0]) + 1, int(largest[1]) + 1]
    if asor_path(dataset_meta.root).is_file():
        labels = read_asor(dataset_meta.root).get("labels", {})
        sizes = [max(sizes[0], len(labels.get("object", []))), max(sizes[1], len(labels.get("color", [])))]
    return sizes


def _distributed_world() -> int:
    """The number of processes of a torch.distributed run (accelerate launch), 1 outside one."""
    if torch.distributed.is_available() and torch.distributed.is_initialized():
        return torch.distributed.get_world_size()
    return 1


def copy_from_main_process(tensors) -> None:
    """Give every process the main process's values of ``tensors`` (in place; what DDP does for the
    parameters it manages when it wraps a module). A no-op in a single process."""
    if _distributed_world() > 1:
        for tensor in tensors:
            torch.distributed.broadcast(tensor.data, src=0)


def average_across_processes(parameters) -> None:
    """Average the gradients of ``parameters`` over the processes of a distributed run (in place), as
    DDP does for the parameters it manages. A no-op in a single process."""
    world = _distributed_world()
    grads = [p.grad for p in parameters if p.grad is not None]
    if world == 1 or not grads:
        return
    flat = torch.cat([g.reshape(-1) for g in grads])
    torch.distributed.all_reduce(flat)
    flat /= world
    offset = 0
    for g in grads:
        g.copy_(flat[offset: offset + g.numel()].view_as(g))
        offset += g.numel()
