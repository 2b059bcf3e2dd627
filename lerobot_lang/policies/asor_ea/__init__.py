"""``--policy.type=asor_ea``: ASOR with explicit attention (seed 001 chapter 5)."""

from .configuration_asor_ea import AsorEAConfig
from .modeling_asor_ea import AsorEAPolicy
from .processor_asor_ea import make_asor_ea_pre_post_processors

__all__ = ["AsorEAConfig", "AsorEAPolicy", "make_asor_ea_pre_post_processors"]
