"""Processors of ASOR-EA: the family's (:func:`~lerobot_lang.policies.vaegan_mdn.processor_vaegan_mdn.make_vaegan_family_processors`)."""

from __future__ import annotations

from typing import Any

from lerobot_lang.policies.vaegan_mdn.processor_vaegan_mdn import Pipelines, make_vaegan_family_processors

from .configuration_asor_ea import AsorEAConfig


def make_asor_ea_pre_post_processors(config: AsorEAConfig, dataset_stats: dict | None = None,
                                     dataset_meta: Any | None = None) -> Pipelines:
    return make_vaegan_family_processors(config, dataset_stats, dataset_meta)
