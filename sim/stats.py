"""Success statistics of a candidate: Wilson interval, adaptive trial count, robustness-aware quality."""

from __future__ import annotations

import numpy as np

from ..common.intervals import wilson_interval  # noqa: F401  (part of this module's API)


def needs_more_trials(successes: int, trials: int, thresholds, confidence: float, max_trials: int) -> bool:
    """True while the Wilson interval straddles a threshold and the cap is not reached."""
    if trials >= max_trials:
        return False
    low, high = wilson_interval(successes, trials, confidence)
    return any(low < t < high for t in thresholds)


def robustness(success: np.ndarray, difficulty: np.ndarray) -> float:
    """How evenly a grasp holds over the parameters: difficulty-weighted success over plain success, in [0, 1].

    ``difficulty`` of a trial is its load ratio (friction force needed over friction force
    available, from mass, force and friction). A grasp that holds only in the easy
    trials (high force and friction, low mass) scores below one that holds everywhere.
    """
    success = np.asarray(success, dtype=float)
    difficulty = np.asarray(difficulty, dtype=float)
    if len(success) == 0 or success.sum() == 0:
        return 0.0
    w = np.maximum(difficulty, 1e-9)
    weighted = float((success * w).sum() / w.sum())
    return float(min(1.0, weighted / success.mean()))


def quality(successes: int, trials: int, robust: float, confidence: float = 0.95) -> float:
    """Library quality in [0, 1]: the Wilson lower bound times the robustness."""
    low, _ = wilson_interval(successes, trials, confidence)
    return float(np.clip(low * robust, 0.0, 1.0))
