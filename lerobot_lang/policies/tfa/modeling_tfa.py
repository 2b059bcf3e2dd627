"""TFA policy (Pay Attention!, seed 001 chapter 4) on the shared VAE-GAN + LSTM-MDN framework."""

from __future__ import annotations

import torch

from lerobot_lang.policies.common.vaegan.losses import class_loss
from lerobot_lang.policies.common.vaegan.modeling_vaegan_base import (
    VaeGanMdnFramework,
    VisualPass,
    make_task_attention,
    sample_and_prior,
)
from lerobot_lang.policies.common.vaegan.networks import apply_attention
from lerobot_lang.policies.common.vaegan.task_codes import target_box_masks

from .configuration_tfa import TFAConfig


class TFAPolicy(VaeGanMdnFramework):
    """E(x, I_c) -> z; G(z) = (x', m'); D on (x, m) real and (x', m') fake; motor on [z ; task]."""

    config_class = TFAConfig
    name = "tfa"
    encoder_uses_task = True
    n_generated_images = 2

    def __init__(self, config: TFAConfig, dataset_stats: dict | None = None, dataset_meta=None, **kwargs):
        super().__init__(config, dataset_stats, dataset_meta, **kwargs)
        self.teacher = None
        if config.teacher == "learned":
            self.teacher = make_task_attention(config)

    def teacher_masked_frame(self, frame, task, class_ids, labels, objects) -> tuple[torch.Tensor, dict]:
        """m, the frame masked by the teacher's attention (Fig. 4.3), and the learned teacher's losses."""
        if self.teacher is None:
            return frame * target_box_masks(objects, class_ids, *frame.shape[-2:]), {}
        attention, shape_logits, colour_logits = self.teacher(frame, task)
        losses = {"teacher_l1": self.config.teacher_l1_weight * attention.mean(),
                  "teacher_class": self.config.teacher_class_weight * class_loss((shape_logits, colour_logits), labels)}
        return apply_attention(frame, attention).detach(), losses  # trained apart: m is only a target

    def visual_pass(self, frames, task, class_ids, labels, objects, rows) -> VisualPass:
        frame = frames[self.config.camera_key]
        seen = rows(frame)  # the frames with visual losses
        masked, teacher_losses = self.teacher_masked_frame(seen, rows(task), rows(class_ids),
                                                           tuple(map(rows, labels)), None if objects is None else rows(objects))
        z, motor, prior = sample_and_prior(*self.encode(frame, task), self.config.motor_latent)
        frame_out, masked_out = self.generator(rows(z))
        return VisualPass(motor_latents=[motor], real_images=[seen, masked],
                          adversarial_pairs=[(frame_out, seen), (masked_out, masked)], prior=prior,
                          extra_losses=teacher_losses)
