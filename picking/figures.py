"""Benchmark figures: grasp success rate and percent cleared, with bootstrap intervals over rounds."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PUBLISHED = {
    # VGN as reported in the GIGA paper (Jiang et al. 2021): success %, cleared %
    ("VGN (GIGA paper)", "packed"): (74.5, 79.2),
    ("VGN (GIGA paper)", "pile"): (60.7, 44.0),
}


@dataclass(frozen=True)
class RoundResult:
    """One round: a carrier filled with objects, emptied by the planner."""

    placed: int
    attempts: int
    successes: int
    removed: int


@dataclass(frozen=True)
class Figure:
    value: float  # percent
    low: float
    high: float


def ratio_with_interval(numerators, denominators, rng: np.random.Generator, resamples: int = 2000, confidence: float = 0.95) -> Figure:
    """Pooled ratio sum(num)/sum(den) in percent with a bootstrap interval resampling rounds."""
    num = np.asarray(numerators, dtype=float)
    den = np.asarray(denominators, dtype=float)
    if den.sum() == 0:
        return Figure(float("nan"), float("nan"), float("nan"))
    value = 100.0 * num.sum() / den.sum()
    idx = rng.integers(0, len(num), size=(resamples, len(num)))
    sums = den[idx].sum(axis=1)
    boot = 100.0 * num[idx].sum(axis=1)[sums > 0] / sums[sums > 0]
    alpha = (1 - confidence) / 2
    low, high = np.quantile(boot, [alpha, 1 - alpha]) if boot.size else (value, value)
    return Figure(value, float(low), float(high))


def summarise(rounds: list, rng: np.random.Generator) -> dict:
    """Success rate and percent cleared of a list of :class:`RoundResult`."""
    return {
        "success": ratio_with_interval([r.successes for r in rounds], [r.attempts for r in rounds], rng),
        "cleared": ratio_with_interval([r.removed for r in rounds], [r.placed for r in rounds], rng),
        "rounds": len(rounds),
        "attempts": int(sum(r.attempts for r in rounds)),
    }


def markdown_table(results: dict) -> str:
    """``results[(planner, mode)] = summarise(...)`` as a Markdown table, published figures beside."""
    lines = ["| planner | mode | success % (95 % CI) | cleared % (95 % CI) | rounds | attempts |", "|---|---|---|---|---|---|"]
    def cell(f: Figure) -> str:
        return "no attempts" if not np.isfinite(f.value) else f"{f.value:.1f} ({f.low:.1f}-{f.high:.1f})"

    for (planner, mode), s in sorted(results.items()):
        lines.append(f"| {planner} | {mode} | {cell(s['success'])} | {cell(s['cleared'])} | {s['rounds']} | {s['attempts']} |")
    for (planner, mode), (su, cl) in PUBLISHED.items():
        lines.append(f"| {planner} | {mode} | {su:.1f} (published) | {cl:.1f} (published) | - | - |")
    return "\n".join(lines) + "\n"
