"""Wilson interval, adaptive trial decision and robustness-aware quality."""

import numpy as np
import pytest

from bingrasp.sim.stats import needs_more_trials, quality, robustness, wilson_interval


def test_wilson_known_values():
    lo, hi = wilson_interval(5, 10, 0.95)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    lo, hi = wilson_interval(10, 10, 0.95)
    assert lo == pytest.approx(0.7225, abs=1e-4) and hi == 1.0
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_more_trials_only_while_a_threshold_is_straddled():
    assert needs_more_trials(7, 10, (0.5, 0.9), 0.95, 40)  # 70 %: interval spans 0.5 and 0.9
    assert not needs_more_trials(0, 10, (0.5, 0.9), 0.95, 40)  # clearly below both
    assert not needs_more_trials(7, 40, (0.5, 0.9), 0.95, 40)  # cap reached


def test_default_thresholds_spend_extra_trials_on_uncertain_candidates_only():
    from bingrasp.sim.config import TrialsConfig

    t = TrialsConfig()
    more = lambda k: needs_more_trials(k, 10, t.thresholds, t.confidence, t.max_trials)  # noqa: E731
    assert not more(10) and not more(0)  # certain to hold, certain to fail
    assert more(5) and more(7)  # 50 % and 70 %: the interval spans one half


def test_robust_grasp_scores_above_one_that_holds_only_when_easy():
    difficulty = np.linspace(0.05, 1.0, 20)
    everywhere = np.ones(20, bool)
    everywhere[[3, 12]] = False
    easy_only = difficulty < 0.55
    assert robustness(everywhere, difficulty) == pytest.approx(1.0, abs=0.1)
    assert robustness(easy_only, difficulty) < 0.7
    assert quality(18, 20, robustness(everywhere, difficulty)) > quality(10, 20, robustness(easy_only, difficulty))
    assert robustness(np.zeros(5, bool), np.ones(5)) == 0.0
