"""Confidence intervals for the rates the tables report (issue 16: every ordering claim with a 95 % interval)."""

from __future__ import annotations

import math


def wilson_interval(successes: int, trials: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The Wilson score interval of a binomial rate (95 % by default): right at 0 and n successes and
    for small n, where the normal approximation's p +- z sqrt(p(1-p)/n) collapses to a point."""
    if trials < 1 or not 0 <= successes <= trials:
        raise ValueError(f"need 0 <= successes <= trials and trials >= 1, got {successes} of {trials}")
    p = successes / trials
    denominator = 1 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
    low = 0.0 if successes == 0 else max(0.0, centre - half)  # exact ends: no float residue at 0 and n
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return low, high


def difference_interval(successes_a: int, trials_a: int, successes_b: int, trials_b: int,
                        z: float = 1.959963984540054) -> tuple[float, float, float]:
    """(p_b - p_a, low, high): Newcombe's hybrid score interval (method 10, 1998) of a difference of
    two rates, from each rate's Wilson interval (95 % by default). It treats the two samples as
    independent, so for two rows scored on the same scenes it is on the wide side."""
    p_a, p_b = successes_a / trials_a, successes_b / trials_b
    low_a, high_a = wilson_interval(successes_a, trials_a, z)
    low_b, high_b = wilson_interval(successes_b, trials_b, z)
    d = p_b - p_a
    return d, d - math.hypot(p_b - low_b, high_a - p_a), d + math.hypot(high_b - p_b, p_a - low_a)
