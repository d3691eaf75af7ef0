"""A tiny grasp library of boxes and cylinders, written by hand (no simulation), for tests and demos.

Follows schemas/grasp_library_object.schema.json and grasp_library_index: one OBJ mesh per
object (one box in millimetres, to exercise ``scale_to_m``), grasps in the object frame
(origin at the centre; grasp frame +z approach, +y closing axis), contacts where the
fingers touch, ten made-up trials per grasp with Wilson statistics. A cylinder's axis is
its z; the ray caster draws it exact, its mesh is a 32-sided prism.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..common.atomic import write_json_atomic, write_text_atomic
from ..common.intervals import wilson_interval
from ..common.library import INDEX_FORMAT, OBJECT_FORMAT

STROKE_M = 0.08  # Panda maximum opening
FINGER_WIDTH_M = 0.02  # Panda finger pad size across the closing axis
GRASP_DEPTH_M = 0.015  # fingertips reach this far into the object from the face the hand comes from
CYLINDER_SIDES = 32
UNIT_SCALE = {"m": 1.0, "mm": 0.001}


@dataclass(frozen=True)
class BoxSpec:
    """A box object: id, full size (m) along its x, y, z, mesh unit, RGB colour (0..1)."""

    object_id: str
    size_m: tuple
    unit: str = "m"
    color: tuple = (0.8, 0.3, 0.2)
    shape = "box"

    @property
    def half(self) -> np.ndarray:
        return np.asarray(self.size_m, float) / 2


@dataclass(frozen=True)
class CylinderSpec:
    """A cylinder object along its z: id, radius and length (m), mesh unit, RGB colour (0..1)."""

    object_id: str
    radius_m: float
    length_m: float
    unit: str = "m"
    color: tuple = (0.3, 0.5, 0.8)
    shape = "cylinder"

    @property
    def size_m(self) -> tuple:
        return (2 * self.radius_m, 2 * self.radius_m, self.length_m)

    @property
    def half(self) -> np.ndarray:
        """Half sizes of the bounding box (r, r, length / 2)."""
        return np.asarray(self.size_m, float) / 2


DEFAULT_BOXES = (
    BoxSpec("box_small", (0.06, 0.04, 0.03), "m", (0.85, 0.35, 0.20)),
    BoxSpec("box_long", (0.14, 0.035, 0.03), "mm", (0.20, 0.65, 0.30)),
    BoxSpec("box_flat", (0.09, 0.07, 0.02), "m", (0.90, 0.80, 0.25)),
)
DEFAULT_CYLINDERS = (
    CylinderSpec("cyl_tall", 0.025, 0.08, "m", (0.30, 0.45, 0.85)),
    CylinderSpec("cyl_long", 0.02, 0.12, "m", (0.65, 0.30, 0.75)),
    CylinderSpec("cyl_wide", 0.035, 0.05, "m", (0.30, 0.75, 0.75)),
)
OBJECT_SETS = {"boxes": DEFAULT_BOXES, "cylinders": DEFAULT_CYLINDERS, "mixed": DEFAULT_BOXES + DEFAULT_CYLINDERS}


def mesh(spec) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (N, 3) metres, triangles (M, 3)) of an object, centred, outward-facing."""
    if spec.shape == "box":
        hx, hy, hz = spec.half
        v = np.array([(sx * hx, sy * hy, sz * hz) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        # corner index = 4*(x>0) + 2*(y>0) + (z>0); quads counter-clockwise seen from outside
        quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
        return v, np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
    n, r, hh = CYLINDER_SIDES, spec.radius_m, spec.length_m / 2
    ang = 2 * np.pi * np.arange(n) / n
    ring = np.stack([r * np.cos(ang), r * np.sin(ang)], axis=1)
    v = np.vstack([np.c_[ring, np.full(n, -hh)], np.c_[ring, np.full(n, hh)], [[0, 0, -hh], [0, 0, hh]]])
    faces = []
    for k in range(n):
        j = (k + 1) % n
        faces += [(k, j, n + j), (k, n + j, n + k), (2 * n, j, k), (2 * n + 1, n + k, n + j)]
    return v, np.array(faces)


def obj_text(spec) -> str:
    """OBJ text of the object's mesh in its unit."""
    v, f = mesh(spec)
    v = v / UNIT_SCALE[spec.unit]
    lines = [f"# bingrasp synthetic {spec.shape} {spec.size_m} m, unit {spec.unit}"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in v]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in f]
    return "\n".join(lines) + "\n"


def _grasp(gid, approach, closing, origin, width, rng) -> dict:
    """A grasp record: frame from approach (+z) and closing (+y) axes, made-up but repeatable trials."""
    z, y = np.asarray(approach, float), np.asarray(closing, float)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = np.cross(y, z), y, z, origin
    base = 0.95 - 5.0 * max(0.0, width - 0.03) + rng.normal(0, 0.05)  # narrower grips hold better
    quality = float(np.clip(base if width <= STROKE_M else 0.0, 0.0, 1.0))
    outcomes = rng.random(10) < quality
    n_success = int(outcomes.sum())
    lo, hi = wilson_interval(n_success, 10)
    p1, p2 = origin - y * width / 2, origin + y * width / 2
    return {
        "grasp_id": gid,
        "centre_index": 0,
        "T_obj_grasp": T.tolist(),
        "width_m": float(width),
        "contacts": [{"point": p1.tolist(), "normal": (-y).tolist()}, {"point": p2.tolist(), "normal": y.tolist()}],
        "trials": [{"success": bool(s)} for s in outcomes],
        "stats": {
            "n_trials": 10,
            "n_success": n_success,
            "success_rate": n_success / 10,
            "wilson_low": lo,
            "wilson_high": hi,
            "confidence": 0.95,
        },
        "quality": quality,
    }


def box_grasps(spec: BoxSpec, rng: np.random.Generator) -> list[dict]:
    """Grasps of a box: approaches along each face normal, closing across each face pair that fits the stroke."""
    half, axes, grasps = spec.half, np.eye(3), []
    for approach_axis in range(3):
        for approach_sign in (-1.0, 1.0):
            approach = approach_sign * axes[approach_axis]
            for closing_axis in range(3):
                width = 2 * half[closing_axis]
                if closing_axis == approach_axis or width > STROKE_M * 1.2:
                    continue
                origin = -approach * (half[approach_axis] - min(GRASP_DEPTH_M, half[approach_axis]))
                grasps.append(_grasp(f"g{len(grasps):03d}", approach, axes[closing_axis], origin, width, rng))
    return grasps


def cylinder_grasps(spec: CylinderSpec, rng: np.random.Generator) -> list[dict]:
    """Grasps of a cylinder: from 8 sides at up to 3 heights (origin on the axis), and onto both caps at 3 rolls."""
    r, hh, grasps = spec.radius_m, spec.length_m / 2, []
    heights = np.linspace(-hh + FINGER_WIDTH_M, hh - FINGER_WIDTH_M, 3) if hh > 2 * FINGER_WIDTH_M else np.zeros(1)
    for phi in np.radians(np.arange(0, 360, 45)):
        approach = -np.array([math.cos(phi), math.sin(phi), 0.0])
        closing = np.cross([0.0, 0.0, 1.0], approach)
        for z in heights:
            grasps.append(_grasp(f"g{len(grasps):03d}", approach, closing, np.array([0.0, 0.0, z]), 2 * r, rng))
    for sign in (-1.0, 1.0):
        approach = np.array([0.0, 0.0, sign])
        for roll in np.radians((0.0, 60.0, 120.0)):
            closing = np.array([math.cos(roll), math.sin(roll), 0.0])
            origin = -approach * (hh - min(GRASP_DEPTH_M, hh))
            grasps.append(_grasp(f"g{len(grasps):03d}", approach, closing, origin, 2 * r, rng))
    return grasps


def write_library(root: str | Path, rng: np.random.Generator, specs=DEFAULT_BOXES, seed: int = 0) -> Path:
    """Write a grasp library of ``specs`` (BoxSpec, CylinderSpec) under ``root``; returns the library folder."""
    root = Path(root)
    entries = []
    for spec in specs:
        text = obj_text(spec)
        mesh_rel = f"meshes/{spec.object_id}.obj"
        write_text_atomic(root / mesh_rel, text)
        grasps = box_grasps(spec, rng) if spec.shape == "box" else cylinder_grasps(spec, rng)
        volume = float(np.prod(spec.size_m)) if spec.shape == "box" else math.pi * spec.radius_m**2 * spec.length_m
        doc = {
            "format": OBJECT_FORMAT,
            "version": "1.0",
            "object_id": spec.object_id,
            "name": spec.object_id.replace("_", " "),
            "generator": {"bingrasp": "synthetic", "note": f"hand-written {spec.shape} library, not simulated"},
            "mesh": {
                "path": mesh_rel,
                "source": f"builtin:{spec.object_id}",
                "sha256": hashlib.sha256(text.encode()).hexdigest(),
                "unit": spec.unit,
                "scale_to_m": UNIT_SCALE[spec.unit],
                "extents_m": [float(s) for s in spec.size_m],
                "volume_m3": volume,
                "watertight": True,
                "shape": spec.shape,
                "color": list(spec.color),
            },
            "gripper": {"name": "franka_panda_hand", "stroke_m": STROKE_M, "finger_width_m": FINGER_WIDTH_M},
            "skeleton": {"method": f"{spec.shape} centre", "points": [[0.0, 0.0, 0.0]], "centres": [[0.0, 0.0, 0.0]]},
            "parameters": {"mass_kg": [0.05, 0.5], "force_n": [5.0, 70.0], "lateral_friction": [0.3, 0.8]},
            "seed": int(seed),
            "grasps": grasps,
        }
        write_json_atomic(root / "objects" / f"{spec.object_id}.json", doc)
        q = [g["quality"] for g in grasps]
        entries.append(
            {
                "object_id": spec.object_id,
                "name": doc["name"],
                "file": f"objects/{spec.object_id}.json",
                "num_grasps": len(grasps),
                "mean_quality": float(np.mean(q)) if q else None,
                "mesh_sha256": doc["mesh"]["sha256"],
            }
        )
    write_json_atomic(
        root / "index.json", {"format": INDEX_FORMAT, "version": "1.0", "generator": {"bingrasp": "synthetic"}, "objects": entries}
    )
    return root
