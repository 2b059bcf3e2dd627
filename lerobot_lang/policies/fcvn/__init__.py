"""``--policy.type=fcvn``: Deb's frame-difference visual controller (Baseline 1 and the attention variant)."""

from .configuration_fcvn import FCVNConfig
from .modeling_fcvn import FCVNPolicy
from .processor_fcvn import make_fcvn_pre_post_processors

__all__ = ["FCVNConfig", "FCVNPolicy", "make_fcvn_pre_post_processors"]
