"""The "[56]" baseline policy: a plain VAE-GAN latent of the whole frame into the LSTM-MDN.

Training and the two-optimiser scheme: :mod:`lerobot_lang.policies.common.vaegan.modeling_vaegan_base`.
"""

from __future__ import annotations

from lerobot_lang.policies.common.vaegan.modeling_vaegan_base import (
    VaeGanMdnFramework,
    VisualPass,
    sample_and_prior,
)

from .configuration_vaegan_mdn import VaeGanMdnConfig


class VaeGanMdnPolicy(VaeGanMdnFramework):
    """E(x) -> z; G(z) reconstructs x (eq 4.8 with one image); the motor network gets [z ; task one-hot]."""

    config_class = VaeGanMdnConfig
    name = "vaegan_mdn"

    def visual_pass(self, frames, task, class_ids, labels, objects, rows) -> VisualPass:
        frame = frames[self.config.camera_key]
        z, motor, prior = sample_and_prior(*self.encode(frame, task), self.config.motor_latent)
        (reconstruction,) = self.generator(rows(z))
        return VisualPass(motor_latents=[motor], real_images=[rows(frame)],
                          adversarial_pairs=[(reconstruction, rows(frame))], prior=prior)
