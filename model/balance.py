"""Where training crops are centred: on grasps as they come, or each object alike (numpy only).

A focused crop (model/augment.py) is centred near one positive grasp of its scene. With
``balance = "grasps"`` every grasp is equally likely, so an object with many labelled grasps
(a box with parallel faces) draws most crops; with ``"objects"`` each object instance in the
scene is equally likely and then each of its grasps. :func:`crop_shares` gives the share of
focused crops each object id can expect over a set of scenes (scenes drawn uniformly, as
training draws them), so the balance can be reported before and after.
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

BALANCE_MODES = ("grasps", "objects")


def grasp_weights(instance_ids: np.ndarray, mode: str) -> np.ndarray:
    """Probability (N,) that each of a scene's N positive grasps centres a focused crop."""
    ids = np.asarray(instance_ids)
    if mode not in BALANCE_MODES:
        raise ValueError(f"balance must be one of {BALANCE_MODES}, got {mode!r}")
    if ids.size == 0:
        return np.zeros(0)
    if mode == "grasps":
        return np.full(ids.size, 1.0 / ids.size)
    _, inverse, counts = np.unique(ids, return_inverse=True, return_counts=True)
    w = 1.0 / (counts[inverse] * len(counts))
    return w / w.sum()


def crop_shares(scenes, mode: str) -> dict[str, float]:
    """{object id: expected share of focused crops} over ``scenes``: (instance_ids, object_ids) per scene, one entry per grasp."""
    share: dict[str, float] = defaultdict(float)
    used = [(np.asarray(i), np.asarray(o)) for i, o in scenes if len(i)]
    for instance_ids, object_ids in used:
        for w, obj in zip(grasp_weights(instance_ids, mode), object_ids):
            share[str(obj)] += w / len(used)
    return dict(sorted(share.items()))


def imbalance(shares: dict[str, float]) -> float:
    """Largest over smallest share (1 = even; inf when an object gets none)."""
    values = list(shares.values())
    if not values:
        return float("nan")
    return max(values) / min(values) if min(values) > 0 else float("inf")


def balance_report(scenes, mode: str) -> dict:
    """What model.json keeps (``balance``): the crop share per object id of ``scenes`` (model/data.Scene, any iterable), centred on
    any grasp alike and as ``mode`` draws them, and the largest over the smallest share of each (None: an object gets none)."""
    pairs = [(s.instance_ids, s.object_ids) for s in scenes]
    before, after = crop_shares(pairs, "grasps"), crop_shares(pairs, mode)
    finite = lambda v: v if math.isfinite(v) else None  # noqa: E731  (JSON has no inf)
    return {
        "mode": mode,
        "scenes": len(pairs),
        "max_over_min": {"grasps": finite(imbalance(before)), mode: finite(imbalance(after))},
        "crop_share": {"grasps": before, mode: after},
    }
