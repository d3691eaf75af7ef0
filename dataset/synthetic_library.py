"""A tiny grasp library of boxes, written by hand (no simulation), for tests and demos.

Follows schemas/grasp_library_object.schema.json and grasp_library_index: one OBJ mesh
per box (one of them in millimetres, to exercise ``scale_to_m``), grasps in the object
frame (origin at the box centre; grasp frame +z approach, +y closing axis), contacts on
the two faces the fingers touch, ten made-up trials per grasp with Wilson statistics.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..common.atomic import write_json_atomic, write_text_atomic
from ..common.library import INDEX_FORMAT, OBJECT_FORMAT

STROKE_M = 0.08
FINGER_WIDTH_M = 0.02


@dataclass(frozen=True)
class BoxSpec:
    """A box object: id, full size (m) along its x, y, z, mesh unit, RGB colour (0..1)."""

    object_id: str
    size_m: tuple
    unit: str = "m"
    color: tuple = (0.8, 0.3, 0.2)


DEFAULT_BOXES = (
    BoxSpec("box_small", (0.06, 0.04, 0.03), "m", (0.85, 0.35, 0.20)),
    BoxSpec("box_long", (0.14, 0.035, 0.03), "mm", (0.20, 0.65, 0.30)),
    BoxSpec("box_flat", (0.09, 0.07, 0.02), "m", (0.90, 0.80, 0.25)),
)

UNIT_SCALE = {"m": 1.0, "mm": 0.001}


def box_obj_text(size_m, unit: str = "m") -> str:
    """OBJ text of a box centred at the origin, outward-facing triangles, in ``unit``."""
    hx, hy, hz = (s / 2 / UNIT_SCALE[unit] for s in size_m)
    corners = [(sx * hx, sy * hy, sz * hz) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    # corner index = 4*(x>0) + 2*(y>0) + (z>0); quads counter-clockwise seen from outside
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    lines = [f"# bingrasp synthetic box {size_m} m, unit {unit}"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in corners]
    for a, b, c, d in quads:
        lines += [f"f {a + 1} {b + 1} {c + 1}", f"f {a + 1} {c + 1} {d + 1}"]
    return "\n".join(lines) + "\n"


def _wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def _grasp_frame(approach, closing, origin) -> list:
    z = np.asarray(approach, float)
    y = np.asarray(closing, float)
    x = np.cross(y, z)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, origin
    return T.tolist()


def box_grasps(spec: BoxSpec, rng: np.random.Generator) -> list[dict]:
    """Grasps of a box: top-down and side approaches, closing across each face pair that fits the stroke."""
    half = np.asarray(spec.size_m) / 2
    axes = np.eye(3)
    grasps = []
    for approach_axis in range(3):
        for approach_sign in (-1.0, 1.0):
            approach = approach_sign * axes[approach_axis]
            for closing_axis in range(3):
                if closing_axis == approach_axis:
                    continue
                width = 2 * half[closing_axis]
                if width > STROKE_M * 1.2:
                    continue
                # fingertips reach 1.5 cm into the box from the face the hand comes from
                depth = min(0.015, half[approach_axis])
                origin = -approach * (half[approach_axis] - depth)
                closing = axes[closing_axis]
                # narrower grips hold better; the quality is made up but repeatable
                base = 0.95 - 5.0 * max(0.0, width - 0.03) + rng.normal(0, 0.05)
                quality = float(np.clip(base if width <= STROKE_M else 0.0, 0.0, 1.0))
                n_trials = 10
                outcomes = rng.random(n_trials) < quality
                n_success = int(outcomes.sum())
                lo, hi = _wilson(n_success, n_trials)
                p1, p2 = origin - closing * half[closing_axis], origin + closing * half[closing_axis]
                gid = f"g{len(grasps):03d}"
                grasps.append({
                    "grasp_id": gid,
                    "centre_index": 0,
                    "T_obj_grasp": _grasp_frame(approach, closing, origin),
                    "width_m": float(width),
                    "contacts": [
                        {"point": p1.tolist(), "normal": (-closing).tolist()},
                        {"point": p2.tolist(), "normal": closing.tolist()},
                    ],
                    "trials": [{"success": bool(s)} for s in outcomes],
                    "stats": {"n_trials": n_trials, "n_success": n_success, "success_rate": n_success / n_trials,
                              "wilson_low": lo, "wilson_high": hi, "confidence": 0.95},
                    "quality": quality,
                })
    return grasps


def write_box_library(root: str | Path, rng: np.random.Generator, boxes=DEFAULT_BOXES, seed: int = 0) -> Path:
    """Write a grasp library of ``boxes`` under ``root``; returns the library folder."""
    root = Path(root)
    entries = []
    for spec in boxes:
        text = box_obj_text(spec.size_m, spec.unit)
        mesh_rel = f"meshes/{spec.object_id}.obj"
        write_text_atomic(root / mesh_rel, text)
        grasps = box_grasps(spec, rng)
        doc = {
            "format": OBJECT_FORMAT,
            "version": "1.0",
            "object_id": spec.object_id,
            "name": spec.object_id.replace("_", " "),
            "generator": {"bingrasp": "synthetic", "note": "hand-written box library, not simulated"},
            "mesh": {
                "path": mesh_rel,
                "source": f"builtin:{spec.object_id}",
                "sha256": hashlib.sha256(text.encode()).hexdigest(),
                "unit": spec.unit,
                "scale_to_m": UNIT_SCALE[spec.unit],
                "extents_m": list(spec.size_m),
                "volume_m3": float(np.prod(spec.size_m)),
                "watertight": True,
                "shape": "box",
                "color": list(spec.color),
            },
            "gripper": {"name": "franka_panda_hand", "stroke_m": STROKE_M, "finger_width_m": FINGER_WIDTH_M},
            "skeleton": {"method": "box centre", "points": [[0.0, 0.0, 0.0]], "centres": [[0.0, 0.0, 0.0]]},
            "parameters": {"mass_kg": [0.05, 0.5], "force_n": [5.0, 70.0], "lateral_friction": [0.3, 0.8]},
            "seed": int(seed),
            "grasps": grasps,
        }
        write_json_atomic(root / "objects" / f"{spec.object_id}.json", doc)
        q = [g["quality"] for g in grasps]
        entries.append({"object_id": spec.object_id, "name": doc["name"], "file": f"objects/{spec.object_id}.json",
                        "num_grasps": len(grasps), "mean_quality": float(np.mean(q)) if q else None,
                        "mesh_sha256": doc["mesh"]["sha256"]})
    write_json_atomic(root / "index.json", {"format": INDEX_FORMAT, "version": "1.0", "generator": {"bingrasp": "synthetic"}, "objects": entries})
    return root
