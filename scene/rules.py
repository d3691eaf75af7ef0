"""The rules a settled bin must keep (no bpy): inside the carrier, not above the rim, no interpenetration;
static (outside) distractors rest on the table, clear of the carrier and of each other.

:func:`check_rules` returns the list of broken rules (empty: the scene is valid).
Interpenetration needs a ``penetration(a, b)`` callable (bl_raycast.SceneRays).
"""

from __future__ import annotations

import numpy as np

from .carrier_geometry import CarrierSpec, inside_violation
from .config import ObjectsConfig
from .surroundings import outside_violations


def check_rules(carrier: CarrierSpec, instances: list, cfg: ObjectsConfig, penetration=None, table=None) -> list[str]:
    """Human-readable descriptions of every broken rule (``table``: surroundings.TableSpec or None, for static distractors)."""
    broken = outside_violations(carrier, table, instances, cfg.inside_tolerance_m)
    world = {inst.instance_id: inst.world_vertices() for inst in instances if inst.dynamic}
    for inst in instances:
        if not inst.dynamic:
            continue
        w = world[inst.instance_id]
        out = inside_violation(carrier, w)
        if out > cfg.inside_tolerance_m:
            broken.append(f"instance {inst.instance_id} ({inst.kind}) is {out * 1000:.1f} mm outside the carrier")
        above = float(w[:, 2].max() - carrier.rim_z)
        if above > cfg.rim_margin_m and carrier.carrier_type != "tray":  # on a tray objects may rise above its low rim
            broken.append(f"instance {inst.instance_id} ({inst.kind}) sticks {above * 1000:.1f} mm above the rim")
    if penetration is not None:
        ids = sorted(world)
        centre = {i: world[i].mean(axis=0) for i in ids}
        radius = {i: np.linalg.norm(world[i] - centre[i], axis=1).max() for i in ids}
        for k, a in enumerate(ids):
            for b in ids[k + 1 :]:
                if np.linalg.norm(centre[a] - centre[b]) > radius[a] + radius[b]:
                    continue
                depth = penetration(a, b)
                if depth > cfg.penetration_tolerance_m:
                    broken.append(f"instances {a} and {b} interpenetrate by {depth * 1000:.1f} mm")
    return broken
