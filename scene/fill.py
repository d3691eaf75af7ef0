"""How full a bin is (no bpy): the annotation's ``fill`` block from a settled scene plan.

Fractions are of the carrier's inner volume: the drafted inner walls integrated from the
inner floor (``floor_z``) to the rim (``rim_z``). A body's volume is its closed mesh's
(:func:`bingrasp.scene.shapes.body_volume`; a mesh without a volume counts its bounding
box, as :class:`bingrasp.scene.library.SceneObject` does). Overlaps between bodies and parts
above the rim are not subtracted: ``volume_fraction`` is the objects' material over the
space they were dropped into, so it can pass 1 only in a heap above the rim.
"""

from __future__ import annotations

import numpy as np

from . import shapes

FILL_KEYS = ("objects", "volume_fraction", "height_fraction", "packaging_volume_fraction")


def inner_volume(carrier) -> float:
    """Inner volume (m^3) of a :class:`~bingrasp.scene.carrier_geometry.CarrierSpec` from its floor to its rim.

    The inner section is a rectangle of half sizes ``a - s t`` and ``b - s t`` at depth ``s``
    below the rim (``t`` = tan(draft)); its area 4 (a - s t)(b - s t) is integrated exactly
    (Simpson's rule on a quadratic), each half size clipped at 0.
    """
    depth = max(float(carrier.rim_z - carrier.floor_z), 0.0)
    if depth == 0.0:
        return 0.0
    z = np.linspace(carrier.rim_z, carrier.floor_z, 3)
    half = np.maximum(carrier.inner_half(z), 0.0)
    area = 4.0 * half[:, 0] * half[:, 1]
    if np.all(half[[0, -1]] > 0):  # no clipping (the half sizes are linear in z): the quadratic is exact
        return float(depth / 6.0 * (area[0] + 4.0 * area[1] + area[2]))
    z = np.linspace(carrier.rim_z, carrier.floor_z, 2001)  # walls meeting above the floor: integrate the clipped area
    half = np.maximum(carrier.inner_half(z), 0.0)
    area = 4.0 * half[:, 0] * half[:, 1]
    return float(depth * (area[:-1] + area[1:]).sum() / 2.0 / (len(z) - 1))


def fill_block(instances, inner_volume_m3: float, floor_z: float, inner_height_m: float, target_volume_fraction=None) -> dict:
    """The ``fill`` block of ``instances`` (:class:`~bingrasp.scene.plan.InstanceSpec`, at their current pose) in a carrier
    of ``inner_volume_m3`` whose inner floor is at ``floor_z`` and ``inner_height_m`` below the rim."""
    objects = [i for i in instances if i.category == "object"]
    packaging = [i for i in instances if i.category == "packaging"]
    vol_obj = sum(shapes.body_volume(i.vertices, i.faces) for i in objects)
    vol_pack = sum(shapes.body_volume(i.vertices, i.faces) for i in packaging)
    top = max((float(i.world_vertices()[:, 2].max()) for i in objects), default=floor_z)
    inner_volume_m3 = max(float(inner_volume_m3), 1e-12)
    block = {
        "objects": len(objects),
        "volume_fraction": float(vol_obj / inner_volume_m3),
        "height_fraction": float(max(top - floor_z, 0.0) / max(float(inner_height_m), 1e-9)),
        "packaging_volume_fraction": float(vol_pack / inner_volume_m3),
        "object_volume_m3": float(vol_obj),
        "inner_volume_m3": float(inner_volume_m3),
    }
    if target_volume_fraction is not None:
        block["target_volume_fraction"] = float(target_volume_fraction)
    return block


def fill_report(plan) -> dict:
    """The ``fill`` block of a settled :class:`~bingrasp.scene.plan.ScenePlan` (poses after physics, else the drop poses).

    ``objects``: instances of category "object"; ``volume_fraction``: their mesh volume over the carrier's inner
    volume; ``height_fraction``: the highest object vertex above the inner floor over the inner height (floor to
    rim); ``packaging_volume_fraction``: the packaging's volume likewise; ``object_volume_m3``, ``inner_volume_m3``;
    ``target_volume_fraction`` when ``[objects] fill_fraction`` drew one (``plan.sampled["fill"]``).
    """
    c = plan.carrier
    target = (plan.sampled or {}).get("fill", {}).get("target_volume_fraction")
    return fill_block(plan.instances, inner_volume(c), c.floor_z, c.rim_z - c.floor_z, target)


def draw_target(objects_config, rng: np.random.Generator):
    """The scene's target volume fraction from ``[objects] fill_fraction``; None (and nothing drawn) when its high end is 0."""
    lo, hi = objects_config.fill_fraction
    if hi <= 0.0:
        return None
    return float(rng.uniform(lo, hi))
