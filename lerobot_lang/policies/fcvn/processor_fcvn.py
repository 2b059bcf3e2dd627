"""Pre/post-processors of FCVN: LanguagePolicies' pipeline, reused.

lerobot's default steps (``rename_observations_processor`` -> ``to_batch_processor`` ->
``device_processor`` -> ``normalizer_processor`` | ``unnormalizer_processor`` -> ``device_processor``)
with LP's normalisation: ``observation.state`` and ``action`` share one widened min-max range; the
detection rows stay raw (the attention module reads them as LP does) and the camera frames keep
lerobot's [0, 1] floats (the model applies ImageNet's mean/std before ResNet-18).
"""

from __future__ import annotations

from typing import Any

from lerobot_lang.policies.languagepolicies.processor_languagepolicies import make_languagepolicies_pre_post_processors

from .configuration_fcvn import FCVNConfig


def make_fcvn_pre_post_processors(config: FCVNConfig, dataset_stats: dict | None = None, dataset_meta: Any | None = None):
    """LP's pipeline pair for ``config`` (it reads ``min_norm_range`` and the features only)."""
    return make_languagepolicies_pre_post_processors(config, dataset_stats=dataset_stats, dataset_meta=dataset_meta)
