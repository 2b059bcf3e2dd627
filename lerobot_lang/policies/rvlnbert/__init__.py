"""``--policy.type=rvlnbert``: a recurrent VLN-BERT-style state-token policy for the tabletop."""

from .configuration_rvlnbert import RVLNBertConfig
from .modeling_rvlnbert import RVLNBertPolicy
from .processor_rvlnbert import make_rvlnbert_pre_post_processors

__all__ = ["RVLNBertConfig", "RVLNBertPolicy", "make_rvlnbert_pre_post_processors"]
