"""The pre/post-processors of every policy type: lerobot's default steps, LanguagePolicies' normalisation.

Pipeline (step names are the ones lerobot passes overrides for): ``rename_observations_processor``
-> ``to_batch_processor`` -> ``device_processor`` -> ``normalizer_processor`` | ``unnormalizer_processor``
-> ``device_processor``. Two LP choices (seed-systems-facts §1.2, §1.6), kept by all types:

* only ``observation.state`` (and ``action``) are min-max normalised; the detection rows
  ``observation.objects`` keep their raw class ids and [0, 1] boxes, camera frames (and the
  training-only ASOR streams) keep lerobot's [0, 1] floats. The saved pipeline works on an env
  without the training-only streams, since the normaliser skips absent keys;
* state and action share one min/max per dimension (see :func:`lp_minmax_stats`) when they name the
  same joints: the action is then the next joint command (LP feeds the model's output back as its
  next input), so both must live in one space. Otherwise (another robot: a 14-d state and a 4-d
  action, say) each is normalised with its own range. The choice is the config's
  ``shared_state_action_range``, decided from the dataset's feature names when the policy is built
  (:func:`~.features.resolve_shared_range`) and saved in config.json.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from lerobot.configs import NormalizationMode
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

from .features import resolve_shared_range

Pipelines = tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]


def minmax_normalization_mapping() -> dict[str, NormalizationMode]:
    """The configs' ``normalization_mapping``: min-max state and action, images left as they are."""
    return {
        "VISUAL": NormalizationMode.IDENTITY,
        "STATE": NormalizationMode.MIN_MAX,
        "ACTION": NormalizationMode.MIN_MAX,
    }


def lp_minmax_stats(stats: dict[str, dict[str, Any]], min_range: float, shared: bool = True) -> dict[str, dict[str, Any]]:
    """``stats`` with the min/max that state and action are normalised with.

    ``shared`` (state and action name the same joints): one min/max per dimension for both, the
    union of both ranges. Otherwise each keeps its own range (any sizes).
    A range narrower than ``min_range`` (a joint that never moves in the data) is widened
    symmetrically to ``min_range``: lerobot would otherwise divide by ~0 and turn sensor noise
    into values far outside [-1, 1]. The episode caches normalise their training episodes with
    the same numbers (:mod:`.episodes` calls this too).
    """
    if OBS_STATE not in stats or ACTION not in stats:
        return stats
    if not shared:
        return {**stats, **{key: {**stats[key], **_widened(_array(stats[key]["min"]), _array(stats[key]["max"]),
                                                            min_range)} for key in (OBS_STATE, ACTION)}}
    low = np.minimum(_array(stats[OBS_STATE]["min"]), _array(stats[ACTION]["min"]))
    high = np.maximum(_array(stats[OBS_STATE]["max"]), _array(stats[ACTION]["max"]))
    shared_range = _widened(low, high, min_range)
    return {**stats, OBS_STATE: {**stats[OBS_STATE], **shared_range}, ACTION: {**stats[ACTION], **shared_range}}


def _widened(low: np.ndarray, high: np.ndarray, min_range: float) -> dict[str, np.ndarray]:
    pad = np.maximum(min_range - (high - low), 0.0) / 2.0
    return {"min": low - pad, "max": high + pad}


def _array(value) -> np.ndarray:
    if isinstance(value, torch.Tensor):
        value = value.detach().cpu().numpy()
    return np.asarray(value, dtype=np.float32)


def make_minmax_pre_post_processors(
    config: Any,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
    dataset_meta: Any | None = None,
) -> Pipelines:
    """lerobot's default pipeline pair, normalising only the state and the action (LP min-max).

    ``config`` is any policy config with ``min_norm_range`` and ``shared_state_action_range``
    (besides lerobot's fields); ``dataset_stats`` defaults to ``dataset_meta.stats`` when only the
    metadata is given. lerobot-train passes only the stats: by then ``make_policy`` has decided
    ``shared_state_action_range`` from the dataset's feature names.
    """
    if dataset_stats is None and dataset_meta is not None:
        dataset_stats = dataset_meta.stats
    shared = resolve_shared_range(config, None if dataset_meta is None else dataset_meta.features)
    stats = lp_minmax_stats(dataset_stats, config.min_norm_range, shared=shared) if dataset_stats else None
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
