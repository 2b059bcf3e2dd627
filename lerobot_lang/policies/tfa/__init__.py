"""``--policy.type=tfa``: Task-Focused Attention (Pay Attention!, seed 001 chapter 4)."""

from .configuration_tfa import TFAConfig
from .modeling_tfa import TFAPolicy
from .processor_tfa import make_tfa_pre_post_processors

__all__ = ["TFAConfig", "TFAPolicy", "make_tfa_pre_post_processors"]
