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
    """Success rate and percent cleared of a list of :class:`RoundResult` (kept under ``per_round``)."""
    return {
        "success": ratio_with_interval([r.successes for r in rounds], [r.attempts for r in rounds], rng),
        "cleared": ratio_with_interval([r.removed for r in rounds], [r.placed for r in rounds], rng),
        "rounds": len(rounds),
        "attempts": int(sum(r.attempts for r in rounds)),
        "per_round": list(rounds),
    }


def _pooled(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """100 * sum(num) / sum(den) along the last axis (nan where the denominator is 0)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return 100.0 * num.sum(axis=-1) / den.sum(axis=-1)


def paired_difference(rounds_a: list, rounds_b: list, rng: np.random.Generator, resamples: int = 2000, confidence: float = 0.95) -> dict:
    """Planner a minus planner b on the same scenes: success and cleared differences (percentage points).

    Round i of both lists must be the same scene (the benchmark's seeds make it so); the
    bootstrap resamples round indices for both planners at once, so the interval reflects
    how the two differ on a scene, not how much scenes differ from each other.
    """
    if len(rounds_a) != len(rounds_b) or not rounds_a:
        raise ValueError(f"paired rounds must match and be non-empty, got {len(rounds_a)} and {len(rounds_b)}")
    if any(a.placed != b.placed for a, b in zip(rounds_a, rounds_b)):
        raise ValueError("paired rounds must be the same scenes (the number of objects placed differs)")
    idx = rng.integers(0, len(rounds_a), size=(resamples, len(rounds_a)))
    alpha = (1 - confidence) / 2
    out = {}
    for key, num, den in (("success", "successes", "attempts"), ("cleared", "removed", "placed")):
        na, da = (np.array([getattr(r, f) for r in rounds_a], float) for f in (num, den))
        nb, db = (np.array([getattr(r, f) for r in rounds_b], float) for f in (num, den))
        value = float(_pooled(na, da) - _pooled(nb, db))
        boot = _pooled(na[idx], da[idx]) - _pooled(nb[idx], db[idx])
        boot = boot[np.isfinite(boot)]
        low, high = np.quantile(boot, [alpha, 1 - alpha]) if boot.size else (np.nan, np.nan)
        out[key] = Figure(value, float(low), float(high))
    return out


def baseline_pairs(planners) -> list:
    """(network planner, baseline) pairs compared like with like: each ``ggcnn...`` planner against
    each baseline with the same suffix (``ggcnn`` vs ``highest``; ``ggcnn+clearance`` vs ``highest+clearance``)."""
    names = list(dict.fromkeys(planners))
    nets = [n for n in names if n.startswith("ggcnn")]
    pairs = []
    for net in nets:
        suffix = net[len("ggcnn") :]
        pairs += [(net, b) for b in names if not b.startswith("ggcnn") and b[len(b.split("+")[0]) :] == suffix]
    return pairs


def difference_text(f: Figure) -> str:
    """A paired difference as '+d (lo to hi)' in points, 'n/a' where it has no value."""
    return "n/a" if not np.isfinite(f.value) else f"{f.value:+.1f} ({f.low:+.1f} to {f.high:+.1f})"


def paired_table(results: dict, rng: np.random.Generator) -> str:
    """Markdown: for each network planner, mode and like-for-like baseline, the paired differences."""
    planners = [p for p, _ in results]
    modes = list(dict.fromkeys(m for _, m in results))
    lines = [
        "| planner | baseline | mode | success difference, points (95 % CI) | cleared difference, points (95 % CI) | ahead on both |",
        "|---|---|---|---|---|---|",
    ]

    rows = 0
    for net, base in baseline_pairs(planners):
        for mode in modes:
            if (net, mode) not in results or (base, mode) not in results:
                continue
            d = paired_difference(results[(net, mode)]["per_round"], results[(base, mode)]["per_round"], rng)
            sure = all(np.isfinite(d[k].low) and d[k].low > 0 for k in ("success", "cleared"))
            ahead = all(d[k].value > 0 for k in ("success", "cleared"))
            verdict = "yes, both intervals above 0" if sure else ("yes, inside the noise" if ahead else "no")
            lines.append(f"| {net} | {base} | {mode} | {difference_text(d['success'])} | {difference_text(d['cleared'])} | {verdict} |")
            rows += 1
    return "\n".join(lines) + "\n" if rows else ""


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
