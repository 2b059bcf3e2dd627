"""Configuration of ASOR-EA, ASOR with explicit attention (``--policy.type=asor_ea``): seed 001 chapter 5.

A task attention network makes a 16x16 map p_TFA = ReLU(sigmoid(psi W_p) - t) over the frame
(eqs 5.8-5.10, t = 0.5); the encoder sees only the masked frame M = O (x) p_TFA (E(M), no text); G(z)
rebuilds the clutter-free frame O' and the masked frame M'. Losses (besides the shared ones):
L_A = the attention's L1 + the shape/colour cross-entropy of the attention-pooled features, and the
code's attention similarity MSE(M_D, M_DA) + MSE(M_EA, M_EAC) (§3.4: the attended view must not
change when clutter is added). Streams: O_D and O_DA (demo, motor loss), O_E (robot only, no
target: only its reconstruction and the L1 term), O_EA and O_EAC; eq 5.5's targets as ASOR-IA's
plus O_E -> O_E. Training data: an ASOR-augmented dataset (``<cam>_asor_da``, ``<cam>_asor_e``,
``<cam>_asor_ea``, ``<cam>_asor_eac``); inference needs only the camera.
The shape/colour labels of the target (discriminator, attention classifier): on our sim the
parsed task's catalog class (``task_code="parse"``, as before); on a dataset without detections the
dataset's ``observation.asor_target`` (the pasted target's [object, colour] labels; its label lists
are read from ``asor.json`` into ``target_label_sizes``), with the task code from the instruction
(``task_code="task_index"``). On such a dataset the pasted target is a drawn cut-out, so the labels
describe the synthetic target of O_EA / O_EAC.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig

from lerobot_lang.policies.common.vaegan.configuration_vaegan_base import (
    VaeGanMdnBaseConfig,
)

ASOR_EA_STREAMS = ("_asor_da", "_asor_e", "_asor_ea", "_asor_eac")


@PreTrainedConfig.register_subclass("asor_ea")
@dataclass
class AsorEAConfig(VaeGanMdnBaseConfig):
    """ASOR-EA: explicit task attention masks the frame before the VAE-GAN."""

    attention_widths: tuple[int, int] = (16, 32)
    """Conv widths of the attention's feature tower (two stride-2 convs and a 3x3 conv)."""
    attention_dim: int = 32
    """d_psi, the width of the combined task/visual features (eq 5.8)."""
    attention_grid: int = 16
    """The map has attention_grid x attention_grid regions (ASOR: 16x16); the features are pooled to it."""
    attention_threshold: float = 0.5
    """t of eq 5.10 (the paper's constant 0.5)."""
    attention_l1_weight: float = 2.0
    """Weight of the mean attention (the code's 2 * l1_norm_att)."""
    attention_class_weight: float = 1.0
    """Weight of the shape + colour cross-entropy of the attention-pooled features (L_A)."""
    attention_similarity_weight: float = 10.0
    """Weight of MSE(M_D, M_DA) + MSE(M_EA, M_EAC) (the code's 10 * att_similarity)."""

    def __post_init__(self):
        super().__post_init__()
        if not 0.0 <= self.attention_threshold < 1.0:
            raise ValueError(f"attention_threshold must be in [0, 1), got {self.attention_threshold}")

    @property
    def training_streams(self) -> tuple[str, ...]:
        return ASOR_EA_STREAMS
