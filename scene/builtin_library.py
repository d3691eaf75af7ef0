"""A small built-in grasp library of primitive shapes, written without the simulation (no bpy).

So the generator works before any grasp simulation has run: a cube, two boxes and a
cylinder, each with analytic antipodal grasps (both pads on opposite parallel faces).
These grasps are NOT simulated: ``generator.simulated`` is false, every grasp has
zero trials, ``quality`` (and ``success_rate``) come from a simple formula and the
Wilson interval is the uninformative [0, 1]. Replace it with a library from
``python -m bingrasp.sim run`` for real data.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from ..common.atomic import write_json_atomic, write_text_atomic
from ..common.version import __version__
from . import shapes

BUILTIN_VERSION = "1"
STROKE_M = 0.08
# object_id: (name, kind, parameters in metres)
SHAPES = {
    "cube_40": ("4 cm cube", "box", (0.04, 0.04, 0.04)),
    "box_60x40x30": ("box 60 x 40 x 30 mm", "box", (0.06, 0.04, 0.03)),
    "bar_120x30x25": ("bar 120 x 30 x 25 mm", "box", (0.12, 0.03, 0.025)),
    "cylinder_r25_h90": ("cylinder r 25 mm, h 90 mm", "cylinder", (0.025, 0.09)),
}


def _frame(approach, closing, origin) -> np.ndarray:
    z = np.asarray(approach, dtype=float) / np.linalg.norm(approach)
    y = np.asarray(closing, dtype=float) / np.linalg.norm(closing)
    x = np.cross(y, z)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, origin
    return T


def _quality(width: float, offset_frac: float) -> float:
    """Analytic stand-in: narrower and more central grasps score higher (0..1)."""
    return float(np.clip(0.95 - 0.35 * width / STROKE_M - 0.4 * offset_frac, 0.05, 1.0))


def _box_grasps(size, pad_depth=0.019):
    half = np.asarray(size) / 2.0
    out = []
    axes = np.eye(3)
    for k in range(3):  # closing axis
        width = 2 * half[k]
        if width > STROKE_M:
            continue
        for a in range(3):
            if a == k:
                continue
            s = 3 - k - a  # the third axis: slide the grasp along it
            for sign in (-1.0, 1.0):
                approach = -sign * axes[a]  # coming from the +sign face towards the object
                depth = min(half[a], pad_depth)
                for frac in (-0.5, 0.0, 0.5) if half[s] > 0.025 else (0.0,):
                    origin = sign * axes[a] * (half[a] - depth) + axes[s] * frac * half[s]
                    T = _frame(approach, axes[k], origin)
                    contacts = [origin - axes[k] * half[k], origin + axes[k] * half[k]]
                    normals = [-axes[k], axes[k]]
                    out.append((T, width, contacts, normals, _quality(width, abs(frac) * 0.5)))
    return out


def _cylinder_grasps(radius, height, pad_depth=0.019):
    out = []
    width = 2 * radius
    if width > STROKE_M:
        return out
    for sign in (-1.0, 1.0):  # from the top and the bottom end
        depth = min(height / 2, pad_depth)
        for ang in np.radians([0, 45, 90, 135]):
            closing = np.array([np.cos(ang), np.sin(ang), 0.0])
            origin = np.array([0, 0, sign * (height / 2 - depth)])
            contacts = [origin - closing * radius, origin + closing * radius]
            out.append((_frame([0, 0, -sign], closing, origin), width, contacts, [-closing, closing], _quality(width, 0.0)))
    for ang in np.radians(np.arange(0, 360, 60)):  # from the side, closing tangentially
        radial = np.array([np.cos(ang), np.sin(ang), 0.0])
        closing = np.array([-np.sin(ang), np.cos(ang), 0.0])
        for frac in (-0.5, 0.0, 0.5):
            origin = radial * max(radius - pad_depth, 0.0) + np.array([0, 0, frac * height / 2])
            # contacts where the closing line through origin meets the surface
            half_chord = np.sqrt(max(radius**2 - np.dot(origin[:2], origin[:2]), 0.0))
            contacts = [origin - closing * half_chord, origin + closing * half_chord]
            out.append(
                (_frame(-radial, closing, origin), 2 * half_chord, contacts, [-closing, closing], _quality(2 * half_chord, abs(frac) * 0.5))
            )
    return out


def _object_doc(object_id, name, kind, params, mesh_rel, sha):
    if kind == "box":
        grasps = _box_grasps(params)
        extents = list(params)
        volume = float(np.prod(params))
    else:
        grasps = _cylinder_grasps(*params)
        extents = [2 * params[0], 2 * params[0], params[1]]
        volume = float(np.pi * params[0] ** 2 * params[1])
    docs = []
    for i, (T, width, contacts, normals, q) in enumerate(grasps):
        docs.append(
            {
                "grasp_id": f"g{i:03d}",
                "T_obj_grasp": np.round(T, 9).tolist(),
                "width_m": round(float(width), 9),
                "contacts": [{"point": np.round(p, 9).tolist(), "normal": np.round(n, 9).tolist()} for p, n in zip(contacts, normals)],
                "trials": [],
                "stats": {"n_trials": 0, "n_success": 0, "success_rate": q, "wilson_low": 0.0, "wilson_high": 1.0, "confidence": 0.95},
                "quality": q,
            }
        )
    return {
        "format": "bingrasp.grasp_library_object",
        "version": "1.0",
        "object_id": object_id,
        "name": name,
        "generator": {
            "name": "bingrasp.scene.builtin_library",
            "bingrasp": __version__,
            "builtin_version": BUILTIN_VERSION,
            "simulated": False,
            "note": "analytic antipodal grasps; quality from a formula, NOT simulated",
        },
        "mesh": {
            "path": mesh_rel,
            "source": f"builtin:{kind}",
            "sha256": sha,
            "unit": "m",
            "scale_to_m": 1.0,
            "extents_m": [float(e) for e in extents],
            "volume_m3": volume,
            "watertight": True,
            "repairs": [],
        },
        "gripper": {"name": "franka_panda", "stroke_m": STROKE_M, "finger_width_m": 0.02, "finger_depth_m": 0.018},
        "skeleton": {"method": "analytic_centre", "points": [[0.0, 0.0, 0.0]], "centres": [[0.0, 0.0, 0.0]]},
        "parameters": {},
        "seed": 0,
        "grasps": docs,
        "summary": {"simulated": False, "num_grasps": len(docs)},
    }


def ensure_builtin_library(root: str | Path) -> Path:
    """Write the built-in library to ``root`` unless a complete one of this version is there; return ``root``."""
    root = Path(root)
    index_path = root / "index.json"
    if index_path.is_file():
        try:
            index = json.loads(index_path.read_text(encoding="utf-8"))
            if index.get("generator", {}).get("builtin_version") == BUILTIN_VERSION and all(
                (root / o["file"]).is_file() for o in index["objects"]
            ):
                return root
        except (json.JSONDecodeError, KeyError, TypeError):
            pass
    entries = []
    for object_id, (name, kind, params) in SHAPES.items():
        verts, faces = shapes.box(params) if kind == "box" else shapes.cylinder(params[0], params[1], 32)
        mesh_rel = f"meshes/{object_id}.obj"
        text = shapes.obj_text(verts, faces)
        write_text_atomic(root / mesh_rel, text)
        sha = hashlib.sha256(text.encode("utf-8")).hexdigest()
        doc = _object_doc(object_id, name, kind, params, mesh_rel, sha)
        write_json_atomic(root / "objects" / f"{object_id}.json", doc)
        quality = [g["quality"] for g in doc["grasps"]]
        entries.append(
            {
                "object_id": object_id,
                "name": name,
                "file": f"objects/{object_id}.json",
                "num_grasps": len(quality),
                "mean_quality": float(np.mean(quality)) if quality else None,
                "mesh_sha256": sha,
            }
        )
    write_json_atomic(
        index_path,
        {
            "format": "bingrasp.grasp_library_index",
            "version": "1.0",
            "generator": {"name": "bingrasp.scene.builtin_library", "builtin_version": BUILTIN_VERSION, "simulated": False},
            "objects": entries,
        },
    )
    return root
