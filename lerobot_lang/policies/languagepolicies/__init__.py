"""``--policy.type=languagepolicies``: LanguagePolicies (NeurIPS 2020) and seed 002's adaptive variant."""

from .configuration_languagepolicies import LanguagePoliciesConfig
from .modeling_languagepolicies import LanguagePoliciesPolicy
from .processor_languagepolicies import make_languagepolicies_pre_post_processors

__all__ = ["LanguagePoliciesConfig", "LanguagePoliciesPolicy", "make_languagepolicies_pre_post_processors"]
