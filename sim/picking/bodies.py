"""The bodies of the classic picking world: carrier boxes and ground, held-out objects, their mass, packed rows.

Plain functions of a PyBullet client and the world's :class:`~.records.PickingConfig`;
:class:`~.world.PickingWorld` (and :class:`~.plan_view.PlanWorld`) call them. World frame as
in world.py: z up, the carrier floor's top face at z = 0, its centre at the origin.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from ..bullet import pybullet
from .objects import ObjectSpec
from .records import PickingConfig

__all__ = ["pose_xyzw", "build_classic_carrier", "create_object", "set_mass_properties", "packed_layout"]


def pose_xyzw(T: np.ndarray) -> tuple:
    """(position, quaternion xyzw) of a 4x4 transform, PyBullet's order."""
    return T[:3, 3].tolist(), Rotation.from_matrix(T[:3, :3]).as_quat().tolist()


def build_classic_carrier(c, cfg: PickingConfig) -> tuple[int, int]:
    """(carrier, ground) body ids: an open box of ``cfg.carrier_inner_m`` with walls ``cfg.wall_m`` thick on a ground slab."""
    L, W, H = cfg.carrier_inner_m
    t = cfg.wall_m
    parts = [
        ((L / 2 + t, W / 2 + t, t / 2), (0, 0, -t / 2)),  # floor, top face at z = 0
        ((t / 2, W / 2 + t, H / 2), (L / 2 + t / 2, 0, H / 2)),
        ((t / 2, W / 2 + t, H / 2), (-L / 2 - t / 2, 0, H / 2)),
        ((L / 2 + t, t / 2, H / 2), (0, W / 2 + t / 2, H / 2)),
        ((L / 2 + t, t / 2, H / 2), (0, -W / 2 - t / 2, H / 2)),
    ]
    shapes = c.createCollisionShapeArray(
        shapeTypes=[pybullet.GEOM_BOX] * 5, halfExtents=[p[0] for p in parts], collisionFramePositions=[p[1] for p in parts]
    )
    visual = c.createVisualShapeArray(
        shapeTypes=[pybullet.GEOM_BOX] * 5, halfExtents=[p[0] for p in parts], visualFramePositions=[p[1] for p in parts]
    )
    carrier = c.createMultiBody(baseMass=0, baseCollisionShapeIndex=shapes, baseVisualShapeIndex=visual)
    c.changeDynamics(carrier, -1, lateralFriction=cfg.lateral_friction)
    # the ground the carrier stands on: the camera sees it around the carrier, as in the rendered training scenes
    ground_shape = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[2.0, 2.0, 0.05])
    ground = c.createMultiBody(
        baseMass=0,
        baseCollisionShapeIndex=ground_shape,
        basePosition=[0, 0, -t - 0.05],
        baseVisualShapeIndex=c.createVisualShape(pybullet.GEOM_BOX, halfExtents=[2.0, 2.0, 0.05]),
    )
    return carrier, ground


def _primitive_shapes(c, spec: ObjectSpec) -> tuple[int, int, np.ndarray]:
    """(collision shape, visual shape, full extents in m) of a box or cylinder spec."""
    if spec.primitive == "box":
        half = [s / 2 for s in spec.size_m]
        col = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
        vis = c.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=[0.8, 0.4, 0.2, 1])
        return col, vis, np.array(spec.size_m)
    if spec.primitive == "cylinder":
        radius, height = spec.size_m
        col = c.createCollisionShape(pybullet.GEOM_CYLINDER, radius=radius, height=height)
        vis = c.createVisualShape(pybullet.GEOM_CYLINDER, radius=radius, length=height, rgbaColor=[0.2, 0.5, 0.8, 1])
        return col, vis, np.array([2 * radius, 2 * radius, height])
    raise ValueError(f"object {spec.name}: needs a urdf or a primitive ('box' or 'cylinder')")


def create_object(c, spec: ObjectSpec, position, orientation, fit_width_m: float) -> tuple[int, np.ndarray]:
    """(body id, extents in m) of ``spec`` loaded at ``position``/``orientation`` (xyzw).

    A URDF whose footprint (world AABB, both x and y) is wider than ``fit_width_m`` is loaded
    again scaled to 0.9 of it, so the jaw can close on it.
    """
    if spec.urdf:
        body = c.loadURDF(spec.urdf, basePosition=position, baseOrientation=orientation)
        lo, hi = (np.array(v) for v in c.getAABB(body))
        extent = hi - lo
        if min(extent[0], extent[1]) > fit_width_m:
            scale = 0.9 * fit_width_m / min(extent[0], extent[1])
            c.removeBody(body)
            body = c.loadURDF(spec.urdf, basePosition=position, baseOrientation=orientation, globalScaling=float(scale))
            lo, hi = (np.array(v) for v in c.getAABB(body))
            extent = hi - lo
        return body, extent
    col, vis, extent = _primitive_shapes(c, spec)
    body = c.createMultiBody(
        baseMass=spec.mass_kg,
        baseCollisionShapeIndex=col,
        baseVisualShapeIndex=vis,
        basePosition=position,
        baseOrientation=orientation,
    )
    return body, extent


def set_mass_properties(c, body: int, mass_kg: float, extent_m, lateral_friction: float) -> None:
    """Realistic mass properties: a solid box of the object's extents (m; random_urdfs' own inertias are not),
    the benchmark's friction."""
    ex, ey, ez = np.maximum(np.asarray(extent_m, dtype=float), 1e-3)
    m = mass_kg
    inertia = [m * (ey * ey + ez * ez) / 12, m * (ex * ex + ez * ez) / 12, m * (ex * ex + ey * ey) / 12]
    c.changeDynamics(
        body,
        -1,
        mass=m,
        localInertiaDiagonal=inertia,
        lateralFriction=lateral_friction,
        spinningFriction=0.001,
        rollingFriction=0.0,
    )


def packed_layout(boxes: list, cfg: PickingConfig, rng: np.random.Generator) -> list:
    """Where each footprint goes in packed rows: the world (x_min, y_min) of box ``i`` (``boxes[i]`` = (lo, hi) AABB).

    Rows along x, ``packed_gap_m`` apart (drawn per gap), stacked along y, about as many
    columns as the carrier's aspect asks; the block sits at the carrier's centre, shifted at
    random by up to ``packed_offset_m`` where the carrier leaves room.
    """
    L, W, _ = cfg.carrier_inner_m
    n = len(boxes)
    cols = max(1, int(round(math.sqrt(n * L / W))))
    rows = [list(range(r, min(r + cols, n))) for r in range(0, n, cols)]
    size = [hi - lo for lo, hi in boxes]
    placed = {}  # body index -> (x_min, y_min) of its footprint in the block
    y = 0.0
    for row in rows:
        x = 0.0
        for i in row:
            placed[i] = (x, y)
            x += size[i][0] + float(rng.uniform(*cfg.packed_gap_m))
        y += max(size[i][1] for i in row) + float(rng.uniform(*cfg.packed_gap_m))
    lo = np.min([[placed[i][0], placed[i][1]] for i in placed], axis=0)
    hi = np.max([[placed[i][0] + size[i][0], placed[i][1] + size[i][1]] for i in placed], axis=0)
    slack = np.maximum(np.array([L, W]) - 0.02 - (hi - lo), 0.0) / 2
    shift = -(lo + hi) / 2 + rng.uniform(-1, 1, 2) * np.minimum(slack, cfg.packed_offset_m)
    return [(placed[i][0] + shift[0], placed[i][1] + shift[1]) for i in range(n)]
