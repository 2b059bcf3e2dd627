"""``--policy.type=vaegan_mdn``: the "[56]" VAE-GAN + LSTM-MDN baseline (its family's base: ``common.vaegan``)."""

from .configuration_vaegan_mdn import VaeGanMdnConfig
from .modeling_vaegan_mdn import VaeGanMdnPolicy
from .processor_vaegan_mdn import make_vaegan_mdn_pre_post_processors

__all__ = ["VaeGanMdnConfig", "VaeGanMdnPolicy", "make_vaegan_mdn_pre_post_processors"]
