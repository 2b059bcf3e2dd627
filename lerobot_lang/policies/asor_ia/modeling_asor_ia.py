"""ASOR-IA policy (seed 001 chapter 5, implicit attention) on the shared VAE-GAN + LSTM-MDN framework."""

from __future__ import annotations

from lerobot_lang.policies.common.vaegan.modeling_vaegan_base import (
    VaeGanMdnFramework,
    VisualPass,
    in_one_pass,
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
        suffixes = tuple(RECONSTRUCTION_TARGETS)
        image = {suffix: frames[self.config.stream_key(suffix)] for suffix in suffixes}
        tasks = [task if suffix in self.motor_streams else rows(task) for suffix in suffixes]
        encoded = dict(zip(suffixes, (sample_and_prior(*encoding, self.config.motor_latent) for encoding
                                      in in_one_pass(self.encode, [image[suffix] for suffix in suffixes], tasks)), strict=True))
        reconstructions = in_one_pass(self.generator, [rows(stream.z) for stream in encoded.values()])
        pairs = [(reconstruction, rows(image[RECONSTRUCTION_TARGETS[suffix]]))
                 for (reconstruction,), suffix in zip(reconstructions, suffixes, strict=True)]
        return VisualPass(motor_latents=[encoded[suffix].motor for suffix in self.motor_streams],
                          real_images=[rows(image[""]), image["_asor_ea"]],  # single-target real frames (eq 5.1)
                          adversarial_pairs=pairs, prior=sum(stream.prior for stream in encoded.values()) / len(encoded))
