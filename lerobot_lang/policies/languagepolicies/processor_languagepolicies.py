"""Pre/post-processors of LanguagePolicies: the shared min-max pipeline (:mod:`lerobot_lang.policies.common.processor_minmax`).

LP's own normalisation, which the other types reuse: only ``observation.state`` and ``action`` are
min-max normalised, with one widened range per dimension shared by both; the detection rows stay raw.
"""

from __future__ import annotations

from typing import Any

from lerobot_lang.policies.common.processor_minmax import (
    Pipelines,
    make_minmax_pre_post_processors,
)

from .configuration_languagepolicies import LanguagePoliciesConfig


def make_languagepolicies_pre_post_processors(config: LanguagePoliciesConfig, dataset_stats: dict | None = None,
                                              dataset_meta: Any | None = None) -> Pipelines:
    """lerobot's default pipeline pair, normalising only the state and the action (LP min-max)."""
    return make_minmax_pre_post_processors(config, dataset_stats=dataset_stats, dataset_meta=dataset_meta)
