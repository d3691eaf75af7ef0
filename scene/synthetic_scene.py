"""The scene config keys the synthetic maker honours (numbers only, no files).

With a :class:`~bingrasp.scene.config.SceneConfig` (``make_dataset(..., scene=...)``,
``python -m bingrasp.dataset synthetic OUT --scene-config FILE``) these keys replace the
synthetic maker's own draws, so a config written for the Blender generator (for example the
bias report's ``rebalance.toml``) steers the synthetic scenes too:

- ``[objects]`` object_ids, counts, count_per_object, total_count, fill_fraction (the
  generator's own count and fill rules, :func:`bingrasp.scene.sampling.sample_counts`);
- ``[camera]`` tilt_deg and height_m (the camera's height above the tray floor, m);
- ``[lights]`` count, types, power_w (W);
- ``[carrier]`` footprints_m (outer length x width, m; the tray keeps its 0.12 m inner
  depth and 1 cm walls), colors and value_jitter (tray scenes);
- ``[packaging]`` flips_count and crumpled_count (their sum is the number of paper flakes).

Every other key is ignored: the synthetic maker has no physics, table, distractors or renderer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import fill, sampling

TRAY_DEPTH_M = 0.12


@dataclass(frozen=True)
class _Body:
    """What the count rules need of an object: its id and mesh volume (m^3)."""

    object_id: str
    volume: float


def _volume(spec) -> float:
    if spec.shape == "cylinder":
        return math.pi * spec.radius_m**2 * spec.length_m
    return float(np.prod(spec.size_m))


def carrier(rng, cc, wall_m: float) -> tuple[str, tuple, list]:
    """(kind, inner size (m), colour) of a tray drawn from ``[carrier]`` footprints_m, colors and value_jitter."""
    length, width = sorted(cc.footprints_m[int(rng.integers(len(cc.footprints_m)))], reverse=True)
    inner = (round(length - 2 * wall_m, 4), round(width - 2 * wall_m, 4), TRAY_DEPTH_M)
    base = np.asarray(cc.colors[int(rng.integers(len(cc.colors)))], float)
    color = np.clip(base * rng.uniform(*cc.value_jitter), 0.0, 1.0).round(4).tolist()
    return f"tray_{round(inner[0] * 1000)}x{round(inner[1] * 1000)}", inner, color


def object_ids(rng, oc, specs: dict, inner) -> list[str]:
    """The scene's objects, one id per instance in a random order, by ``[objects]``' count (or fill) rule."""
    use = list(oc.object_ids) or sorted(specs)
    unknown = sorted({*use, *oc.counts} - set(specs))
    if unknown:
        raise ValueError(
            f"[objects] object_ids / counts: {', '.join(unknown)} not in the synthetic object set ({', '.join(sorted(specs))}); "
            "name those objects or use another --object-set"
        )
    bodies = [_Body(oid, _volume(specs[oid])) for oid in use]
    target = fill.draw_target(oc, rng) if inner is not None else None
    volume = None if target is None else target * float(np.prod(inner))
    counts = sampling.sample_counts(oc, bodies, rng, volume)
    ids = [b.object_id for b, n in zip(bodies, counts) for _ in range(n)]
    return [ids[k] for k in rng.permutation(len(ids))]


def packaging_count(rng, pc) -> int:
    """Paper flakes in the scene: ``[packaging]`` flips_count plus crumpled_count, for the kinds listed."""
    n = 0
    for kind, (lo, hi) in (("flips", pc.flips_count), ("crumpled", pc.crumpled_count)):
        if kind in pc.kinds:
            n += int(rng.integers(lo, hi + 1))
    return n


def camera(rng, cam, target_z: float) -> tuple[float, float]:
    """(distance to the look-at point (m), tilt (rad)) from ``[camera]`` tilt_deg and height_m (above the tray floor)."""
    tilt = math.radians(rng.uniform(*cam.tilt_deg))
    height = rng.uniform(*cam.height_m)
    return max(height - target_z, 0.1) / math.cos(tilt), tilt


def lights(lc) -> tuple[tuple, tuple, tuple]:
    """(count interval, types, power interval (W)) of ``[lights]``."""
    return tuple(lc.count), tuple(lc.types), tuple(lc.power_w)


__all__ = ["TRAY_DEPTH_M", "camera", "carrier", "lights", "object_ids", "packaging_count"]
