"""Pre/post-processors of rvlnbert: the shared min-max pipeline (:mod:`lerobot_lang.policies.common.processor_minmax`).

``observation.state`` and ``action`` share one widened min-max range; the detection rows stay raw
(the B.1 box encoding wants the image-normalised boxes) and camera frames keep lerobot's [0, 1] floats.
"""

from __future__ import annotations

from typing import Any

from lerobot_lang.policies.common.processor_minmax import (
    Pipelines,
    make_minmax_pre_post_processors,
)

from .configuration_rvlnbert import RVLNBertConfig


def make_rvlnbert_pre_post_processors(config: RVLNBertConfig, dataset_stats: dict | None = None,
                                      dataset_meta: Any | None = None) -> Pipelines:
    return make_minmax_pre_post_processors(config, dataset_stats=dataset_stats, dataset_meta=dataset_meta)
