"""Pre/post-processors of the VAE-GAN family (all four types use :func:`make_vaegan_family_processors`).

lerobot's default steps, by their usual names (``rename_observations_processor`` ->
``to_batch_processor`` -> ``device_processor`` -> ``normalizer_processor`` | ``unnormalizer_processor``
-> ``device_processor``): images stay in [0, 1] (lerobot-train and lerobot-eval divide uint8 by 255),
``observation.state`` and ``action`` are min-max normalised with one shared range per joint
(LanguagePolicies' :func:`lp_minmax_stats`: the action is the next joint command, so both live in
one space, and joints that never move are widened to ``min_norm_range``). The detection rows and
the training-only ASOR streams pass unchanged; the saved pipeline works on an env that has none of
the training-only streams, since the normaliser skips absent keys.
"""

from __future__ import annotations

from typing import Any

import torch
from lerobot.processor import (
    AddBatchDimensionProcessorStep,
    DeviceProcessorStep,
    NormalizerProcessorStep,
    PolicyAction,
    PolicyProcessorPipeline,
    RenameObservationsProcessorStep,
    UnnormalizerProcessorStep,
    make_policy_processor_pipelines,
)
from lerobot.utils.constants import OBS_STATE

from lerobot_lang.policies.languagepolicies.processor_languagepolicies import lp_minmax_stats

from .configuration_vaegan_mdn import VaeGanMdnConfig
from .framework import VaeGanMdnBaseConfig

Pipelines = tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]


def make_vaegan_family_processors(config: VaeGanMdnBaseConfig, dataset_stats: dict | None = None,
                                  dataset_meta: Any | None = None) -> Pipelines:
    """lerobot's default pipeline pair, normalising only the state and the action."""
    if dataset_stats is None and dataset_meta is not None:
        dataset_stats = dataset_meta.stats
    stats = lp_minmax_stats(dataset_stats, config.min_norm_range) if dataset_stats else None
    features = {**config.input_features, **config.output_features}
    input_steps = [
        RenameObservationsProcessorStep(rename_map={}),
        AddBatchDimensionProcessorStep(),
        DeviceProcessorStep(device=config.device),
        NormalizerProcessorStep(features=features, norm_map=config.normalization_mapping, stats=stats,
                                normalize_observation_keys={OBS_STATE}),
    ]
    output_steps = [
        UnnormalizerProcessorStep(features=config.output_features, norm_map=config.normalization_mapping, stats=stats),
        DeviceProcessorStep(device="cpu"),
    ]
    return make_policy_processor_pipelines(input_steps, output_steps)


def make_vaegan_mdn_pre_post_processors(config: VaeGanMdnConfig, dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
                                        dataset_meta: Any | None = None) -> Pipelines:
    return make_vaegan_family_processors(config, dataset_stats, dataset_meta)
