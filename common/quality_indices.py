"""Quality indices of a library grasp, by name, from its stored trials and stats (numpy only).

An index maps one grasp record of a library object file (``trials``, ``stats``,
``quality``; schemas/grasp_library_object.schema.json) to a quality in [0, 1]:

``robust``        the library's own quality (sim/trials.py writes it): Wilson lower bound
                  of the trial counts times the robustness; reproduces the stored quality
                  of an unchanged library exactly.
``wilson``        the Wilson lower bound of successes / trials at the library's confidence.
``success_rate``  successes / trials.
``module:func``   a user function, imported by name, called as ``func(trials, stats)``
                  (copies of the grasp's trial records and stats); must return a number
                  in [0, 1]. Only code named on the command line runs, nothing read from files.

Built-in values are rounded to :data:`DECIMALS` places, as the library writes them.
"""

from __future__ import annotations

import copy
import importlib
import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .intervals import wilson_interval

DECIMALS = 5  # the library's precision of quality, stats.wilson_low and stats.robustness
DEFAULT_CONFIDENCE = 0.95  # of the Wilson interval when a grasp's stats name none (sim's [trials] default)
LOAD_KEYS = ("mass_kg", "force_n", "lateral_friction")


class QualityIndexError(ValueError):
    """An index cannot be found or cannot score a grasp; the message names the index, the grasp and the fix."""


def robustness(success, difficulty) -> float:
    """How evenly a grasp holds over the parameters: difficulty-weighted success over plain success, in [0, 1].

    ``difficulty`` of a trial is its load ratio (friction force needed over friction force
    available, from mass, force and friction). A grasp that holds only in the easy
    trials (high force and friction, low mass) scores below one that holds everywhere.
    A common factor of all difficulties (the acceleration) does not change the result.
    """
    success = np.asarray(success, dtype=float)
    difficulty = np.asarray(difficulty, dtype=float)
    if len(success) == 0 or success.sum() == 0:
        return 0.0
    w = np.maximum(difficulty, 1e-9)
    weighted = float((success * w).sum() / w.sum())
    return float(min(1.0, weighted / success.mean()))


def quality(successes: int, trials: int, robust: float, confidence: float = DEFAULT_CONFIDENCE) -> float:
    """Library quality in [0, 1]: the Wilson lower bound times the robustness."""
    low, _ = wilson_interval(successes, trials, confidence)
    return float(np.clip(low * robust, 0.0, 1.0))


def counts(grasp: dict) -> tuple[int, int]:
    """(successes, trials) of a grasp record: from its trial records, else from its stats."""
    trials = grasp.get("trials") or []
    if trials:
        return sum(1 for t in trials if t.get("success") is True), len(trials)
    stats = grasp.get("stats") or {}
    return int(stats.get("n_success", 0)), int(stats.get("n_trials", 0))


def confidence(grasp: dict) -> float:
    """The confidence of the grasp's Wilson interval (stats.confidence, else 0.95)."""
    return float((grasp.get("stats") or {}).get("confidence", DEFAULT_CONFIDENCE))


def _need_trials(grasp: dict) -> tuple[int, int]:
    k, n = counts(grasp)
    if n <= 0:
        raise QualityIndexError("has no trials (neither trial records nor stats.n_trials); resimulate the object")
    return k, n


def success_rate_index(grasp: dict) -> float:
    """successes / trials."""
    k, n = _need_trials(grasp)
    return round(k / n, DECIMALS)


def wilson_index(grasp: dict) -> float:
    """The Wilson lower bound of successes / trials at the grasp's confidence."""
    k, n = _need_trials(grasp)
    return round(wilson_interval(k, n, confidence(grasp))[0], DECIMALS)


def grasp_robustness(grasp: dict) -> float:
    """stats.robustness (sim's value from the unrounded trials), else computed from the trials' load data."""
    stats = grasp.get("stats") or {}
    if "robustness" in stats:
        return float(stats["robustness"])
    trials = grasp.get("trials") or []
    if trials and all(all(isinstance(t.get(key), (int, float)) for key in LOAD_KEYS) for t in trials):
        success = [t.get("success") is True for t in trials]
        difficulty = [t["mass_kg"] / max(2.0 * t["lateral_friction"] * t["force_n"], 1e-9) for t in trials]
        return robustness(success, difficulty)
    raise QualityIndexError(
        f"has no stats.robustness and its trials lack {'/'.join(LOAD_KEYS)}, so no robustness; use --index wilson or resimulate the object"
    )


def robust_index(grasp: dict) -> float:
    """Wilson lower bound times robustness, as the library computes its quality.

    stats.robustness is written to 5 places; where the product agrees with the stored
    quality to that precision, the stored value (made from the unrounded robustness) is kept.
    """
    k, n = _need_trials(grasp)
    value = round(quality(k, n, grasp_robustness(grasp), confidence(grasp)), DECIMALS)
    stored = grasp.get("quality")
    if isinstance(stored, (int, float)) and abs(value - stored) <= 10.0**-DECIMALS * (1 + 1e-6):
        return float(stored)
    return value


BUILTIN = {"robust": robust_index, "wilson": wilson_index, "success_rate": success_rate_index}


@dataclass(frozen=True)
class QualityIndex:
    """A resolved index: its name as given and the function ``grasp record -> quality``."""

    name: str
    function: Callable
    builtin: bool

    def score(self, grasp: dict, where: str) -> float:
        """The grasp's quality in [0, 1]; ``where`` (e.g. ``object/grasp``) names the grasp in errors."""
        if self.builtin:
            try:
                return self.function(grasp)
            except QualityIndexError as err:
                raise QualityIndexError(f"grasp {where}: quality index {self.name!r}: {err}") from None
        try:
            value = self.function(copy.deepcopy(grasp.get("trials") or []), copy.deepcopy(grasp.get("stats") or {}))
        except Exception as err:  # the user's code: name it, the grasp and what it raised
            raise QualityIndexError(
                f"grasp {where}: quality function {self.name!r} raised {type(err).__name__}: {err}; fix the function"
            ) from None
        ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value) and 0.0 <= value <= 1.0
        if not ok:
            raise QualityIndexError(
                f"grasp {where}: quality function {self.name!r} returned {value!r}; it must return a number in [0, 1] (fix the function)"
            )
        return float(value)


def resolve(name: str) -> QualityIndex:
    """The index called ``name``: a built-in or ``module:function`` (imported now)."""
    if name in BUILTIN:
        return QualityIndex(name, BUILTIN[name], True)
    known = ", ".join(BUILTIN)
    if not isinstance(name, str) or name.count(":") != 1 or not all(name.split(":")):
        raise QualityIndexError(f"quality index {name!r}: not a built-in ({known}) nor 'module:function'; pass one of those")
    module_name, attr = name.split(":")
    try:
        target = importlib.import_module(module_name)
    except ImportError as err:
        raise QualityIndexError(f"quality index {name!r}: cannot import module {module_name!r} ({err}); put it on PYTHONPATH") from None
    for part in attr.split("."):
        if not hasattr(target, part):
            raise QualityIndexError(f"quality index {name!r}: module {module_name!r} has no {attr!r}; check the function's name")
        target = getattr(target, part)
    if not callable(target):
        raise QualityIndexError(f"quality index {name!r}: {attr!r} is not a function; name a function f(trials, stats) -> float")
    return QualityIndex(name, target, False)


__all__ = ["BUILTIN", "DECIMALS", "QualityIndex", "QualityIndexError", "confidence", "counts", "quality", "resolve", "robustness"]
