"""Configuration of the "[56]" baseline (``--policy.type=vaegan_mdn``): Rahmatizadeh et al. 2018.

Seed 001 chapter 2 and Table 5.1's "w/o att. [56]" column: a VAE-GAN whose latent z (of the whole
frame, no attention, no text in the encoder) feeds the 3-layer LSTM-MDN together with a one-hot of
the task. Our task one-hot is over the catalog's 23 target classes (``task_code="parse"``, our sim)
or over the dataset's task table (``task_code="task_index"``, any LeRobot dataset). Shared fields and sizes:
:class:`~lerobot_lang.policies.common.vaegan.configuration_vaegan_base.VaeGanMdnBaseConfig`.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig

from lerobot_lang.policies.common.vaegan.configuration_vaegan_base import (
    VaeGanMdnBaseConfig,
)


@PreTrainedConfig.register_subclass("vaegan_mdn")
@dataclass
class VaeGanMdnConfig(VaeGanMdnBaseConfig):
    """[56]: E(x) -> z -> G(z) = x'; D classifies target shape/colour or "fake"; motor on [z ; task ; state].

    All fields are the shared ones (d_z 64, widths 16-32-64-64 on 64x64 frames, LSTM 3x100, K = 20).
    """
