"""``--policy.type=vaegan_mdn``: the "[56]" VAE-GAN + LSTM-MDN baseline, and the framework of its family.

This package also holds what ``tfa``, ``asor_ia`` and ``asor_ea`` share: the networks
(``networks``), losses (``losses``), the task codes parsed from the sentence (``task_codes``), the
training/inference body with its two optimisers (``framework``) and the processors.
"""

from .configuration_vaegan_mdn import VaeGanMdnConfig
from .modeling_vaegan_mdn import VaeGanMdnPolicy
from .processor_vaegan_mdn import make_vaegan_mdn_pre_post_processors

__all__ = ["VaeGanMdnConfig", "VaeGanMdnPolicy", "make_vaegan_mdn_pre_post_processors"]
