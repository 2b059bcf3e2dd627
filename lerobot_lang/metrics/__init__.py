"""Evaluation metrics: LanguagePolicies' table (seed-systems-facts §1.8) and nDTW/SDTW path fidelity (§5.2)."""

from .dtw import DEFAULT_D_TH, dtw_distance, ndtw, sdtw
from .episode import InteractionResult, from_env_infos
from .intervals import difference_interval, wilson_interval
from .lp import (
    FEATURE_ORDER,
    LP_PAPER,
    METRICS,
    attention_accuracy,
    balls_in_target_rate,
    detection_rate,
    distance_to_target_cm,
    feature_success_rates,
    format_markdown,
    interaction_mae,
    lp_table,
    pick_success_rate,
    pour_success_rate,
    quantity_difference,
    resample,
    sequential_success_rate,
    trajectory_mae,
)

__all__ = [
    "DEFAULT_D_TH",
    "FEATURE_ORDER",
    "LP_PAPER",
    "METRICS",
    "InteractionResult",
    "attention_accuracy",
    "balls_in_target_rate",
    "detection_rate",
    "distance_to_target_cm",
    "dtw_distance",
    "feature_success_rates",
    "format_markdown",
    "from_env_infos",
    "interaction_mae",
    "lp_table",
    "ndtw",
    "pick_success_rate",
    "pour_success_rate",
    "quantity_difference",
    "resample",
    "sdtw",
    "sequential_success_rate",
    "trajectory_mae",
    "difference_interval",
    "wilson_interval",
]
