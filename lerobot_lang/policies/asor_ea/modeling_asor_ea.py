"""ASOR-EA policy (seed 001 chapter 5, explicit attention) on the shared VAE-GAN + LSTM-MDN framework."""

from __future__ import annotations

import torch
import torch.nn.functional as F

from lerobot_lang.policies.common.vaegan.losses import class_loss
from lerobot_lang.policies.common.vaegan.modeling_vaegan_base import (
    VaeGanMdnFramework,
    VisualPass,
    in_one_pass,
    make_task_attention,
    sample_and_prior,
)
from lerobot_lang.policies.common.vaegan.networks import apply_attention

from .configuration_asor_ea import AsorEAConfig

# Each input stream and the clean stream G must rebuild from its latent (eq 5.5, plus O_E -> O_E).
RECONSTRUCTION_TARGETS = {"": "", "_asor_da": "", "_asor_e": "_asor_e", "_asor_ea": "_asor_ea", "_asor_eac": "_asor_ea"}
WITHOUT_TARGET = ("_asor_e",)  # robot only: nothing to classify


class AsorEAPolicy(VaeGanMdnFramework):
    """p_TFA = attention(O, T); M = O (x) p_TFA; E(M) -> z; G(z) = (O', M'); motor on [z ; task]."""

    config_class = AsorEAConfig
    name = "asor_ea"
    n_generated_images = 2
    motor_streams = ("", "_asor_da")

    def __init__(self, config: AsorEAConfig, dataset_stats: dict | None = None, dataset_meta=None, **kwargs):
        super().__init__(config, dataset_stats, dataset_meta, **kwargs)
        self.attention = make_task_attention(config)

    def attend(self, image: torch.Tensor, task: torch.Tensor):
        """(p_TFA (B,1,g,g), masked frame M, (shape logits, colour logits))."""
        attention, shape_logits, colour_logits = self.attention(image, task)
        return attention, apply_attention(image, attention), (shape_logits, colour_logits)

    def encode(self, image: torch.Tensor, task: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """E(M): the encoder sees only the masked frame, never the task (Sec. "ASOR with Explicit Attention")."""
        return self.encoder(self.attend(image, task)[1])

    def visual_pass(self, frames, task, class_ids, labels, objects, rows) -> VisualPass:
        c = self.config
        suffixes = tuple(RECONSTRUCTION_TARGETS)
        image = {suffix: frames[c.stream_key(suffix)] for suffix in suffixes}
        motor = {suffix: suffix in self.motor_streams for suffix in suffixes}  # every frame, else only rows' frames
        tasks = [task if motor[suffix] else rows(task) for suffix in suffixes]
        attended = dict(zip(suffixes, in_one_pass(self.attention, [image[s] for s in suffixes], tasks), strict=True))
        masked = {suffix: apply_attention(image[suffix], attended[suffix][0]) for suffix in suffixes}
        encoded = [sample_and_prior(*encoding, c.motor_latent)
                   for encoding in in_one_pass(self.encoder, [masked[suffix] for suffix in suffixes])]
        generated = in_one_pass(self.generator, [rows(stream.z) for stream in encoded])
        adversarial, masked_pairs, l1, classification = [], [], [], []
        for suffix, (frame_out, masked_out) in zip(suffixes, generated, strict=True):
            attention, *logits = attended[suffix]
            adversarial.append((frame_out, rows(image[RECONSTRUCTION_TARGETS[suffix]])))  # only O' goes to D
            masked_pairs.append((masked_out, rows(masked[suffix]).detach()))  # code: no gradient into the attention
            l1.append(attention.mean())
            if suffix not in WITHOUT_TARGET:
                classification.append(class_loss(tuple(logits), labels if motor[suffix] else tuple(map(rows, labels))))
        motor_latents = {suffix: stream.motor for suffix, stream in zip(suffixes, encoded, strict=True)}
        priors = [stream.prior for stream in encoded]
        similarity = (F.mse_loss(masked[""], masked["_asor_da"]) + F.mse_loss(masked["_asor_ea"], masked["_asor_eac"]))
        extra = {
            "attention_l1": c.attention_l1_weight * torch.stack(l1).mean(),
            "attention_class": c.attention_class_weight * torch.stack(classification).mean(),
            "attention_similarity": c.attention_similarity_weight * similarity,
        }
        return VisualPass(motor_latents=[motor_latents[suffix] for suffix in self.motor_streams], real_images=[rows(image[""]), image["_asor_ea"]],
                          adversarial_pairs=adversarial, reconstruction_pairs=masked_pairs,
                          prior=sum(priors) / len(priors), extra_losses=extra)
