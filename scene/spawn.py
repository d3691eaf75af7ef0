"""Packed release poses inside the carrier (no bpy): bodies start just above the pile they will form.

The sampled plan releases every body above the rim, stacking bounding spheres where
they meet, so a 30-body bin starts as towers half a metre high: the top bodies fall
far, hit the pile at metres per second (thin packaging tunnels), and the pile needs
many frames to come to rest. :func:`pack_release_poses` keeps each body's sampled
orientation and replaces its position: bodies are dropped one by one onto a height
map of the carrier's opening (cells of ``cell_m``), each at the lowest of a few random
spots where its world bounding box fits inside the inner walls, ``gap`` above what is
already there. The boxes are disjoint, so nothing starts interpenetrating, and each
body falls only a few millimetres. World frame: z up (carrier_geometry).
"""

from __future__ import annotations

import numpy as np

from .carrier_geometry import CarrierSpec

WALL_CLEARANCE_M = 0.002


def pack_release_poses(
    bodies,
    carrier: CarrierSpec,
    rng: np.random.Generator,
    gap_m=(0.002, 0.008),
    candidates: int = 12,
    cell_m: float = 0.005,
    box_kinds=(),
    box_padding: float = 0.0,
) -> float:
    """Move each body of ``bodies`` (InstanceSpec, in order) to a packed release position; returns the top of the pile (m).

    ``gap_m``: interval of the free drop below each body's box (m); ``candidates``: random
    spots tried per body (the lowest wins); ``box_kinds``: kinds that collide as their local
    bounding box grown by ``box_padding`` (that turned box, not just their vertices, must stay
    clear of the others).
    """
    half = np.maximum(carrier.inner_half(carrier.floor_z) - WALL_CLEARANCE_M, cell_m)  # the draft narrows the bin downwards
    n = np.maximum(np.ceil(2 * half / cell_m).astype(int), 1)
    height = np.full((n[0], n[1]), float(carrier.floor_z))
    cell = 2 * half / n
    top = float(carrier.floor_z)
    for body in bodies:
        R = body.T_world_obj[:3, :3]
        if body.kind in box_kinds:
            lo, hi = _world_box(body.vertices, R, 1.0 + box_padding)
        else:
            v = np.asarray(body.vertices, dtype=float) @ R.T
            lo, hi = v.min(axis=0), v.max(axis=0)
        ext = (hi - lo)[:2] / 2
        mid = (hi + lo)[:2] / 2
        room = np.maximum(half - ext, 0.0)
        xy = rng.uniform(-room, room, size=(candidates, 2))
        gap = float(rng.uniform(*gap_m))
        first = np.clip(np.floor((xy - ext + half) / cell).astype(int), 0, n - 1)
        last = np.maximum(np.clip(np.ceil((xy + ext + half) / cell).astype(int), 0, n), first + 1)
        bases = [height[a0:a1, b0:b1].max() for (a0, b0), (a1, b1) in zip(first.tolist(), last.tolist())]
        k = int(np.argmin(bases))
        base, c = float(bases[k]), xy[k]
        (i0, j0), (i1, j1) = first[k], last[k]
        bottom = base + gap
        height[i0:i1, j0:j1] = bottom + (hi[2] - lo[2])
        top = max(top, bottom + hi[2] - lo[2])
        T = body.T_world_drop.copy()
        T[:3, 3] = (c[0] - mid[0], c[1] - mid[1], bottom - lo[2])
        body.T_world_drop = T
    return top


def _world_box(vertices, R: np.ndarray, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """World-axis bounds of the body's local bounding box, scaled about the origin and turned by ``R`` (holds the mesh and its BOX shape)."""
    v = np.asarray(vertices, dtype=float)
    a, b = v.min(axis=0) * scale, v.max(axis=0) * scale
    corners = np.array([[x, y, z] for x in (a[0], b[0]) for y in (a[1], b[1]) for z in (a[2], b[2])]) @ R.T
    return corners.min(axis=0), corners.max(axis=0)
