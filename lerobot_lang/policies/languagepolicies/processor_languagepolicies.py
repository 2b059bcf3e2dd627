"""Pre/post-processors of the LanguagePolicies policy: lerobot's default steps, LP's normalisation.

Pipeline (step names are the ones lerobot passes overrides for): ``rename_observations_processor``
-> ``to_batch_processor`` -> ``device_processor`` -> ``normalizer_processor`` | ``unnormalizer_processor``
-> ``device_processor``. Two LP choices (seed-systems-facts §1.2, §1.6):

* only ``observation.state`` (and ``action``) are min-max normalised; the detection rows
  ``observation.objects`` keep their raw class ids and [0, 1] boxes, and images are ignored;
* state and action share one min/max per dimension (see :func:`lp_minmax_stats`): the model's
  output is fed back as its next input during training, so both must live in one space.
"""

from __future__ import annotations

from typing import Any

import numpy as np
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
from lerobot.utils.constants import ACTION, OBS_STATE

from .configuration_languagepolicies import LanguagePoliciesConfig


def lp_minmax_stats(stats: dict[str, dict[str, Any]], min_range: float) -> dict[str, dict[str, Any]]:
    """``stats`` with one min/max per dimension for state and action: the union of both ranges.

    A range narrower than ``min_range`` (a joint that never moves in the data) is widened
    symmetrically to ``min_range``: lerobot would otherwise divide by ~0 and turn sensor noise
    into values far outside [-1, 1]. The policy normalises its training episodes with the same
    numbers (``LanguagePoliciesPolicy`` calls this too).
    """
    if OBS_STATE not in stats or ACTION not in stats:
        return stats
    low = np.minimum(_array(stats[OBS_STATE]["min"]), _array(stats[ACTION]["min"]))
    high = np.maximum(_array(stats[OBS_STATE]["max"]), _array(stats[ACTION]["max"]))
    pad = np.maximum(min_range - (high - low), 0.0) / 2.0
    shared = {"min": low - pad, "max": high + pad}
    return {**stats, OBS_STATE: {**stats[OBS_STATE], **shared}, ACTION: {**stats[ACTION], **shared}}


def _array(value) -> np.ndarray:
    if isinstance(value, torch.Tensor):
        value = value.detach().cpu().numpy()
    return np.asarray(value, dtype=np.float32)


def make_languagepolicies_pre_post_processors(
    config: LanguagePoliciesConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
    dataset_meta: Any | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """lerobot's default pipeline pair, normalising only the state and the action (LP min-max).

    ``dataset_stats`` defaults to ``dataset_meta.stats`` when only the metadata is given.
    """
    if dataset_stats is None and dataset_meta is not None:
        dataset_stats = dataset_meta.stats
    stats = lp_minmax_stats(dataset_stats, config.min_norm_range) if dataset_stats else None
    features = {**config.input_features, **config.output_features}
    input_steps = [
        RenameObservationsProcessorStep(rename_map={}),
        AddBatchDimensionProcessorStep(),
        DeviceProcessorStep(device=config.device),
        NormalizerProcessorStep(
            features=features,
            norm_map=config.normalization_mapping,
            stats=stats,
            normalize_observation_keys={OBS_STATE},
        ),
    ]
    output_steps = [
        UnnormalizerProcessorStep(features=config.output_features, norm_map=config.normalization_mapping, stats=stats),
        DeviceProcessorStep(device="cpu"),
    ]
    return make_policy_processor_pipelines(input_steps, output_steps)
