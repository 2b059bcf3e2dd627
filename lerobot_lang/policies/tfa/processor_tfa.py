"""Pre/post-processors of TFA: the shared min-max pipeline (:mod:`lerobot_lang.policies.common.processor_minmax`)."""

from __future__ import annotations

from typing import Any

from lerobot_lang.policies.common.processor_minmax import (
    Pipelines,
    make_minmax_pre_post_processors,
)

from .configuration_tfa import TFAConfig


def make_tfa_pre_post_processors(config: TFAConfig, dataset_stats: dict | None = None,
                                 dataset_meta: Any | None = None) -> Pipelines:
    return make_minmax_pre_post_processors(config, dataset_stats=dataset_stats, dataset_meta=dataset_meta)
