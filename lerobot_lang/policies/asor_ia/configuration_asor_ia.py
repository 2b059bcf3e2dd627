"""Configuration of ASOR-IA, ASOR with implicit attention (``--policy.type=asor_ia``): seed 001 chapter 5.

E(O, T) -> z with the task injected in the middle of the conv tower (Fig. 5.2); G(z) must rebuild
the scene *without* clutter: eq 5.5's four terms O_D -> O_D, O_DA -> O_D, O_EA -> O_EA and
O_EAC -> O_EA (the clean frame from the cluttered latent); D's real images are the single-target
O_D and O_EA (eq 5.1), its fakes the four reconstructions and G(noise) (eqs 5.2, 5.3). The motor
loss is on the demo streams O_D and O_DA (the code's ½(MDN(z_dem) + MDN(z_dem_mix))).

Training data: an ASOR-augmented dataset (``lerobot-lang augment asor``) with, for the camera
``camera_key`` = ``observation.images.<cam>``: ``<cam>_asor_da`` (O_DA), ``<cam>_asor_ea`` (O_EA)
and ``<cam>_asor_eac`` (O_EAC). Inference needs only the camera itself.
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

ASOR_IA_STREAMS = ("_asor_da", "_asor_ea", "_asor_eac")


@PreTrainedConfig.register_subclass("asor_ia")
@dataclass
class AsorIAConfig(VaeGanMdnBaseConfig):
    """ASOR-IA: task-conditioned VAE-GAN trained to reconstruct clean frames from cluttered ones.

    All fields are the shared ones (sizes: see ``VaeGanMdnBaseConfig``).
    """

    @property
    def training_streams(self) -> tuple[str, ...]:
        return ASOR_IA_STREAMS
