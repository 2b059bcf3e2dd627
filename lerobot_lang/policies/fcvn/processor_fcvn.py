"""Pre/post-processors of FCVN: the shared min-max pipeline (:mod:`lerobot_lang.policies.common.processor_minmax`).

``observation.state`` and ``action`` share one widened min-max range; the detection rows stay raw
(the attention module reads them as LP does) and the camera frames keep lerobot's [0, 1] floats
(the model applies ImageNet's mean/std before ResNet-18).
"""

from __future__ import annotations

from typing import Any

from lerobot_lang.policies.common.processor_minmax import (
    Pipelines,
    make_minmax_pre_post_processors,
)

from .configuration_fcvn import FCVNConfig


def make_fcvn_pre_post_processors(config: FCVNConfig, dataset_stats: dict | None = None,
                                  dataset_meta: Any | None = None) -> Pipelines:
    return make_minmax_pre_post_processors(config, dataset_stats=dataset_stats, dataset_meta=dataset_meta)
