"""Where training crops are centred: on grasps as they come, on each object alike, or on each object and grasp type alike.

A focused crop (model/augment.py) is centred near one positive grasp of its scene. With
``balance = "grasps"`` every grasp is equally likely, so an object with many labelled grasps
(a box with parallel faces) draws most crops; with ``"objects"`` each object instance in the
scene is equally likely and then each of its grasps; with ``"objects+types"`` each instance is
equally likely, then each grasp type present on it, then each grasp of that type.

A grasp's type is its approach class, read from the annotation's ``T_cam_grasp`` (camera frame):
the angle between the approach axis (grasp +z) and the camera's optical axis (+z) is ``top_down``
up to 30 deg, ``oblique`` up to 60 deg, ``side`` beyond (``unknown`` without a pose). It is chosen
because every annotation holds it, whatever library or generator wrote the scene, and because the
approach is what a top-down network is biased by: a box's parallel faces seen from above give many
near-vertical grasps, a lying cylinder mostly oblique ones. (A parallel-face class would need the
library's contacts, which a dataset need not carry.) Balancing types within an instance cannot undo a bias between
instances: where a pose offers one type only (a lying cylinder, oblique), that instance's crops stay of that type.

:func:`crop_shares` gives the share of focused crops each object id (or grasp type) can expect over
a set of scenes (scenes drawn uniformly, as training draws them), so the balance can be reported
before and after.
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

BALANCE_MODES = ("grasps", "objects", "objects+types")
GRASP_TYPES = ("top_down", "oblique", "side", "unknown")
TYPE_LIMITS_DEG = (30.0, 60.0)  # approach to optical axis: top_down up to the first, oblique up to the second


def grasp_type(T_cam_grasp) -> str:
    """The approach class of an annotation grasp pose (4x4 nested list or array, camera frame); see the module docstring."""
    try:
        cos_z = float(np.clip(np.asarray(T_cam_grasp, float)[2, 2], -1.0, 1.0))
    except (TypeError, ValueError, IndexError):
        return "unknown"
    if not math.isfinite(cos_z):
        return "unknown"
    angle = math.degrees(math.acos(cos_z))
    return GRASP_TYPES[0] if angle <= TYPE_LIMITS_DEG[0] else GRASP_TYPES[1] if angle <= TYPE_LIMITS_DEG[1] else GRASP_TYPES[2]


def _even(groups: np.ndarray) -> np.ndarray:
    """Weights (N,) giving each distinct value of ``groups`` the same total, split evenly among its members."""
    _, inverse, counts = np.unique(groups, return_inverse=True, return_counts=True)
    return 1.0 / (counts[inverse] * len(counts))


def grasp_weights(instance_ids: np.ndarray, mode: str, types=None) -> np.ndarray:
    """Probability (N,) that each of a scene's N positive grasps centres a focused crop; ``types``: their grasp types (N,)."""
    ids = np.asarray(instance_ids)
    if mode not in BALANCE_MODES:
        raise ValueError(f"balance must be one of {BALANCE_MODES}, got {mode!r}")
    if ids.size == 0:
        return np.zeros(0)
    if mode == "grasps":
        return np.full(ids.size, 1.0 / ids.size)
    w = _even(ids)
    if mode == "objects+types":
        kinds = np.full(ids.size, "unknown", dtype=object) if types is None else np.asarray(types, dtype=object)
        for inst in np.unique(ids):
            on = ids == inst
            w[on] = w[on].sum() * _even(kinds[on].astype(str))
    return w / w.sum()


def crop_shares(scenes, mode: str, by: str = "object") -> dict[str, float]:
    """{object id (``by="object"``) or grasp type (``by="type"``): expected share of focused crops} over ``scenes``:
    (instance_ids, object_ids[, types]) per scene, one entry per grasp."""
    share: dict[str, float] = defaultdict(float)
    used = [tuple(np.asarray(a) for a in s) for s in scenes if len(s[0])]
    for entry in used:
        ids, objs = entry[0], entry[1]
        kinds = entry[2] if len(entry) > 2 and entry[2] is not None else np.full(len(ids), "unknown", dtype=object)
        keys = objs if by == "object" else kinds
        for w, key in zip(grasp_weights(ids, mode, kinds), keys):
            share[str(key)] += w / len(used)
    return dict(sorted(share.items()))


def imbalance(shares: dict[str, float]) -> float:
    """Largest over smallest share (1 = even; inf when an object gets none)."""
    values = list(shares.values())
    if not values:
        return float("nan")
    return max(values) / min(values) if min(values) > 0 else float("inf")


def balance_report(scenes, mode: str) -> dict:
    """What model.json keeps (``balance``): the crop share per object id and per grasp type of ``scenes`` (model/data.Scene, any
    iterable), centred on any grasp alike and as ``mode`` draws them, and the largest over the smallest share of each (None: one
    gets none)."""
    triples = [(s.instance_ids, s.object_ids, getattr(s, "grasp_types", None)) for s in scenes]
    finite = lambda v: v if math.isfinite(v) else None  # noqa: E731  (JSON has no inf)
    out = {"mode": mode, "scenes": len(triples)}
    for by, suffix in (("object", ""), ("type", "_by_type")):
        before, after = crop_shares(triples, "grasps", by), crop_shares(triples, mode, by)
        out[f"max_over_min{suffix}"] = {"grasps": finite(imbalance(before)), mode: finite(imbalance(after))}
        out[f"crop_share{suffix}"] = {"grasps": before, mode: after}
    return out


def balance_lines(report: dict) -> list[str]:
    """What training prints of a :func:`balance_report`: the imbalance by object and by grasp type, and the type shares."""
    mode = report["mode"]
    lines = []
    for suffix, what in (("", "object"), ("_by_type", "grasp type")):
        shares = report.get(f"crop_share{suffix}")
        if not shares:
            continue  # a report of an older version
        ratio = {k: "-" if v is None else f"{v:.1f}" for k, v in report[f"max_over_min{suffix}"].items()}
        lines.append(
            f"crops by {what} ({len(shares['grasps'])} {what}s, {report['scenes']} scenes): largest share / smallest "
            f"{ratio['grasps']} centred on any grasp, {ratio[mode]} as trained (balance {mode})"
        )
    if report.get("crop_share_by_type"):
        before, after = report["crop_share_by_type"]["grasps"], report["crop_share_by_type"][mode]
        lines.append(
            "crop share by grasp type, any grasp -> as trained: "
            + ", ".join(f"{t} {100 * before[t]:.0f} -> {100 * after.get(t, 0):.0f} %" for t in before)
        )
    return lines
