"""``--policy.type=asor_ia``: ASOR with implicit attention (seed 001 chapter 5)."""

from .configuration_asor_ia import AsorIAConfig
from .modeling_asor_ia import AsorIAPolicy
from .processor_asor_ia import make_asor_ia_pre_post_processors

__all__ = ["AsorIAConfig", "AsorIAPolicy", "make_asor_ia_pre_post_processors"]
