"""Imbalance figures of a dataset's statistics: counts over fixed bins and how far they are from even.

Each quantity the scene config steers (objects, camera tilt and height, light power, count and
type, carrier footprint and colour, packaging pieces, fill level) is counted over the bins of a
reference domain: the scene config's range of that quantity (its defaults, widened by the
dataset's own config when it is a scene config and by every observed value), cut into
``bins`` equal parts (integers: whole numbers per bin; choices: one bin per choice of the
defaults and the dataset's config, one of any two within 3 cm or 0.05 in colour, observed values
go to the nearest choice). The same dataset gives the same bins before and after extra
scenes that stay inside the domain, so the figures compare:

- ``ratio``: largest over smallest share of a bin (1 = even; inf when a bin is empty);
- ``distance``: total variation distance from even, 0.5 * sum |share - 1 / bins| (0 = even,
  towards 1 when everything is in one of many bins).

dataset/rebalance.py turns the under-represented bins into a scene config.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..common.config_fields import Section, integer, number
from ..scene.config import SceneConfig


@dataclass(frozen=True)
class BalanceConfig(Section):
    """Options of the imbalance figures and the rebalance config ([balance] of the report's --config)."""

    section: ClassVar[str] = "balance"
    bins: int = integer(6, lo=2, hi=50, help="bins of an interval quantity (camera tilt, height, light power, packaging, fill)")
    under_share: float = number(0.8, gt=0.0, hi=1.0, help="a bin is under-represented below this times the even share")


@dataclass(frozen=True)
class Histogram:
    """Counts of one quantity over its bins; ``bins`` holds (low, high) per bin for intervals, else ()."""

    name: str  # what is counted, with its unit
    key: str  # the scene config key that steers it ("[camera] tilt_deg"), "" for none
    labels: tuple
    counts: tuple
    bins: tuple = ()
    integer: bool = False  # integer bins: both ends included
    per_scene: bool = True  # one count per scene (else per instance or light)
    choices: tuple = field(default=(), compare=False)  # the config values of categorical bins

    @property
    def total(self) -> int:
        return int(sum(self.counts))

    @property
    def shares(self) -> np.ndarray:
        return np.asarray(self.counts, float) / max(self.total, 1)

    @property
    def ratio(self) -> float:
        """Largest over smallest share (inf when a bin is empty, 1 with one bin)."""
        c = np.asarray(self.counts, float)
        return float(c.max() / c.min()) if c.min() > 0 else math.inf

    @property
    def distance(self) -> float:
        """Total variation distance of the shares from even (0 = even)."""
        return float(0.5 * np.abs(self.shares - 1.0 / len(self.counts)).sum())

    def under(self, under_share: float) -> list[int]:
        """Indices of the bins whose count is below ``under_share`` times the even count."""
        even = self.total / len(self.counts)
        return [k for k, c in enumerate(self.counts) if c < under_share * even]

    def row(self) -> dict:
        """JSON-friendly figures (ratio None when a bin is empty)."""
        ratio = self.ratio
        return {
            "name": self.name,
            "key": self.key,
            "bins": len(self.counts),
            "total": self.total,
            "ratio": None if math.isinf(ratio) else round(ratio, 4),
            "empty_bins": int(sum(c == 0 for c in self.counts)),
            "distance": round(self.distance, 4),
            "counts": dict(zip(self.labels, (int(c) for c in self.counts))),
        }


def interval_bins(lo: float, hi: float, n: int) -> tuple:
    """``n`` equal (low, high) bins over [lo, hi] (one bin when lo == hi)."""
    if hi <= lo:
        return ((float(lo), float(hi)),)
    edges = np.linspace(lo, hi, n + 1)
    return tuple((float(a), float(b)) for a, b in zip(edges[:-1], edges[1:]))


def int_bins(lo: int, hi: int, n: int) -> tuple:
    """At most ``n`` bins of whole numbers (low, high both included) over [lo, hi]."""
    width = max(1, math.ceil((hi - lo + 1) / n))
    return tuple((a, min(a + width - 1, hi)) for a in range(lo, hi + 1, width))


def _domain(values, *ranges) -> tuple[float, float]:
    values = np.asarray(values, float)
    lo = min([r[0] for r in ranges] + ([float(values.min())] if len(values) else []))
    hi = max([r[1] for r in ranges] + ([float(values.max())] if len(values) else []))
    return lo, hi


def _fmt(x: float) -> str:
    return f"{x:.3g}"


def interval_histogram(name, key, values, ranges, n, integer=False, per_scene=True) -> Histogram:
    """Counts of ``values`` over the bins of the domain spanned by ``ranges`` and the values."""
    values = np.asarray(values, float)
    lo, hi = _domain(values, *ranges)
    if integer:
        bins = int_bins(int(math.floor(lo)), int(math.ceil(hi)), n)
        idx = np.searchsorted([b[1] for b in bins], np.round(values), side="left")
        labels = tuple(str(a) if a == b else f"{a}-{b}" for a, b in bins)
    else:
        bins = interval_bins(lo, hi, n)
        idx = np.clip(np.searchsorted([b[1] for b in bins], values, side="left"), 0, len(bins) - 1)
        labels = tuple(f"{_fmt(a)}-{_fmt(b)}" for a, b in bins)
    counts = np.bincount(np.clip(idx, 0, len(bins) - 1), minlength=len(bins)) if len(values) else np.zeros(len(bins), int)
    return Histogram(name, key, labels, tuple(int(c) for c in counts), bins, integer, per_scene)


def nearest_histogram(name, key, values, choices, per_scene=True) -> Histogram:
    """Counts of vectors ``values`` (N, D) at their nearest of ``choices`` (K, D)."""
    choices = tuple(tuple(float(x) for x in c) for c in choices)
    values = np.asarray(values, float).reshape(-1, len(choices[0]))
    counts = np.zeros(len(choices), int)
    if len(values):
        d = np.linalg.norm(values[:, None, :] - np.asarray(choices)[None, :, :], axis=2)
        counts = np.bincount(d.argmin(axis=1), minlength=len(choices))
    labels = tuple(" x ".join(_fmt(x) for x in c) for c in choices)
    return Histogram(name, key, labels, tuple(int(c) for c in counts), per_scene=per_scene, choices=choices)


def merged_choices(lists, tol: float) -> tuple:
    """The choices of several lists in order, one of any that lie within ``tol`` (Euclidean) of an earlier one."""
    out = []
    for c in (tuple(float(x) for x in c) for lst in lists for c in lst):
        if all(np.linalg.norm(np.subtract(c, o)) > tol for o in out):
            out.append(c)
    return tuple(out)


def counter_histogram(name, key, counter, names, per_scene=False) -> Histogram:
    """Counts of a Counter over ``names`` plus every name it holds (sorted)."""
    labels = tuple(sorted(set(names) | set(counter)))
    return Histogram(name, key, labels, tuple(int(counter.get(n, 0)) for n in labels), per_scene=per_scene, choices=labels)


def figures(s: dict, base: SceneConfig | None = None, cfg: BalanceConfig = BalanceConfig()) -> list[Histogram]:
    """The imbalance histograms of collected statistics ``s`` (dataset/stats.py); ``base``: the dataset's own scene config."""
    ref = SceneConfig()
    refs = [ref] + ([base] if base is not None else [])
    n = cfg.bins
    known = set(s.get("object_shapes", {})) | set(s["instances_per_object"])
    out = [
        counter_histogram("object instances per object", "[objects] counts", s["instances_per_object"], known),
        counter_histogram("reachable grasps per object", "", s["reachable_per_object"], known),
        interval_histogram("camera tilt (deg)", "[camera] tilt_deg", s["camera_tilt_deg"], [r.camera.tilt_deg for r in refs], n),
        interval_histogram("camera height (m)", "[camera] height_m", s["camera_height_m"], [r.camera.height_m for r in refs], n),
        interval_histogram("light power (W)", "[lights] power_w", s["light_power_w"], [r.lights.power_w for r in refs], n, per_scene=False),
        interval_histogram("lights per scene", "[lights] count", s["lights_per_scene"], [r.lights.count for r in refs], n, True),
        counter_histogram("light types", "[lights] types", s["light_types"], {t for r in refs for t in r.lights.types}),
    ]
    if len(s.get("carrier_outer_m", ())):
        feet = merged_choices([[sorted(f, reverse=True) for f in r.carrier.footprints_m] for r in refs], 0.03)
        out.append(nearest_histogram("carrier footprint (m)", "[carrier] footprints_m", s["carrier_outer_m"], feet))
    if len(s["carrier_colors"]):
        colors = merged_choices([r.carrier.colors for r in refs], 0.05)
        out.append(nearest_histogram("carrier colour (linear RGB)", "[carrier] colors", s["carrier_colors"], colors))
    pack = [(0, r.packaging.flips_count[1] + r.packaging.crumpled_count[1]) for r in refs]
    out.append(interval_histogram("packaging pieces per scene", "[packaging] flips_count", s["packaging_per_scene"], pack, n, True))
    fill = s.get("fill_volume_fraction", ())
    if len(fill):
        ranges = [(0.0, 0.5)] + [(0.0, r.objects.fill_fraction[1]) for r in refs]
        out.append(interval_histogram("fill: objects' volume / inner volume", "[objects] fill_fraction", fill, ranges, n))
    return [h for h in out if h.total > 0 or h.key == "[objects] counts"]


def table_rows(hists: list[Histogram]) -> list[tuple[str, str, str, str, str]]:
    """The report's balance table: (quantity, bins, largest / smallest share, empty bins, distance from even)."""
    rows = []
    for h in hists:
        r = h.row()
        ratio = "inf" if r["ratio"] is None else f"{r['ratio']:.2f}"
        rows.append((h.name, str(r["bins"]), ratio, str(r["empty_bins"]), f"{r['distance']:.3f}"))
    return rows


__all__ = ["BalanceConfig", "Histogram", "figures", "int_bins", "interval_bins", "interval_histogram", "table_rows"]
