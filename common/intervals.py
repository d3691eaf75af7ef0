"""Confidence intervals of success rates (standard library only)."""

from __future__ import annotations

import math
from statistics import NormalDist


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion; (0, 1) for no trials."""
    if trials <= 0:
        return 0.0, 1.0
    z = NormalDist().inv_cdf(0.5 + confidence / 2)
    p = successes / trials
    denom = 1 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def difference_interval(a: int, n: int, b: int, m: int, confidence: float = 0.95) -> tuple[float, float, float]:
    """(a/n - b/m, low, high): Newcombe's hybrid Wilson interval of the difference of two independent proportions."""
    p, q = a / n if n else 0.0, b / m if m else 0.0
    (l1, u1), (l2, u2) = wilson_interval(a, n, confidence), wilson_interval(b, m, confidence)
    d = p - q
    return d, d - math.sqrt((p - l1) ** 2 + (u2 - q) ** 2), d + math.sqrt((u1 - p) ** 2 + (q - l2) ** 2)
