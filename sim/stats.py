"""Success statistics of a candidate: Wilson interval, adaptive trial count, robustness-aware quality."""

from __future__ import annotations

from ..common.intervals import wilson_interval  # noqa: F401  (part of this module's API)
from ..common.quality_indices import quality, robustness  # noqa: F401  (the library's quality, one home: common/)


def needs_more_trials(successes: int, trials: int, thresholds, confidence: float, max_trials: int) -> bool:
    """True while the Wilson interval straddles a threshold and the cap is not reached."""
    if trials >= max_trials:
        return False
    low, high = wilson_interval(successes, trials, confidence)
    return any(low < t < high for t in thresholds)
