"""ASOR-IA policy (seed 001 chapter 5, implicit attention) on the shared VAE-GAN + LSTM-MDN framework."""

from __future__ import annotations

from lerobot_lang.policies.common.vaegan.modeling_vaegan_base import (
    VaeGanMdnFramework,
    VisualPass,
    sample_and_prior,
)

from .configuration_asor_ia import AsorIAConfig

# Each input stream and the clean stream G must rebuild from its latent (eq 5.5).
RECONSTRUCTION_TARGETS = {"": "", "_asor_da": "", "_asor_ea": "_asor_ea", "_asor_eac": "_asor_ea"}


class AsorIAPolicy(VaeGanMdnFramework):
    """E(O, T) -> z for O_D, O_DA, O_EA, O_EAC; G(z) rebuilds the clutter-free frame (eq 5.5)."""

    config_class = AsorIAConfig
    name = "asor_ia"
    encoder_uses_task = True
    motor_streams = ("", "_asor_da")

    def visual_pass(self, frames, task, class_ids, labels, objects, rows) -> VisualPass:
        image = {suffix: frames[self.config.stream_key(suffix)] for suffix in RECONSTRUCTION_TARGETS}
        latents, motor_latents, priors, pairs = {}, {}, [], []
        for suffix, target in RECONSTRUCTION_TARGETS.items():
            stream_task = task if suffix in self.motor_streams else rows(task)
            latents[suffix], motor_latents[suffix], prior = sample_and_prior(
                *self.encode(image[suffix], stream_task), self.config.motor_latent)
            priors.append(prior)
            (reconstruction,) = self.generator(rows(latents[suffix]))
            pairs.append((reconstruction, rows(image[target])))
        return VisualPass(motor_latents=[motor_latents[suffix] for suffix in self.motor_streams],
                          real_images=[rows(image[""]), image["_asor_ea"]],  # single-target real frames (eq 5.1)
                          adversarial_pairs=pairs, prior=sum(priors) / len(priors))
