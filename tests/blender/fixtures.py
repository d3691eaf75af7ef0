"""Fixtures for the bin-scene tests: a hand-made grasp library of a 4 cm cube with known grasps,
and small scene configs that run in seconds."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from bingrasp.common import schemas
from bingrasp.scene import shapes

CUBE = 0.04


def grasp_frame(approach, closing, origin) -> np.ndarray:
    z = np.asarray(approach, float)
    y = np.asarray(closing, float)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = np.cross(y, z), y, z, origin
    return T


# grasp id -> (T_obj_grasp, width): poses in the cube's frame (origin at its centre)
CUBE_GRASPS = {
    "top_x": (grasp_frame([0, 0, -1], [1, 0, 0], [0, 0, 0.0]), CUBE),  # from above, closing along x
    "top_y": (grasp_frame([0, 0, -1], [0, 1, 0], [0, 0, 0.0]), CUBE),  # from above, closing along y
    "side": (grasp_frame([-1, 0, 0], [0, 1, 0], [0.0, 0, 0]), CUBE),  # horizontal approach: outside a 45 deg cone
    "low_x": (grasp_frame([0, 0, -1], [1, 0, 0], [0, 0, -0.016]), CUBE),  # pads reach below the cube's bottom
    "too_wide": (grasp_frame([0, 0, -1], [1, 0, 0], [0, 0, 0.0]), 0.1),  # wider than the 8 cm stroke
}


def write_cube_library(root: Path) -> Path:
    """A schema-valid library with one object, ``cube``, and the grasps of :data:`CUBE_GRASPS`."""
    root = Path(root)
    (root / "meshes").mkdir(parents=True, exist_ok=True)
    (root / "objects").mkdir(exist_ok=True)
    verts, faces = shapes.box((CUBE, CUBE, CUBE))
    text = shapes.obj_text(verts, faces)
    (root / "meshes" / "cube.obj").write_text(text)
    sha = hashlib.sha256(text.encode()).hexdigest()
    grasps = []
    for k, (gid, (T, width)) in enumerate(CUBE_GRASPS.items()):
        y = T[:3, 1]
        o = T[:3, 3]
        grasps.append(
            {
                "grasp_id": gid,
                "T_obj_grasp": T.tolist(),
                "width_m": width,
                "contacts": [
                    {"point": (o - y * width / 2).tolist(), "normal": (-y).tolist()},
                    {"point": (o + y * width / 2).tolist(), "normal": y.tolist()},
                ],
                "trials": [{"success": True}] * 10,
                "stats": {"n_trials": 10, "n_success": 8, "success_rate": 0.8, "wilson_low": 0.49, "wilson_high": 0.94},
                "quality": 0.9 - 0.1 * k,
            }
        )
    doc = {
        "format": "bingrasp.grasp_library_object",
        "version": "1.0",
        "object_id": "cube",
        "name": "4 cm cube",
        "mesh": {"path": "meshes/cube.obj", "sha256": sha, "unit": "m", "scale_to_m": 1.0},
        "gripper": {"name": "franka_panda", "stroke_m": 0.08},
        "skeleton": {"points": [[0, 0, 0]], "centres": [[0, 0, 0]]},
        "parameters": {},
        "seed": 0,
        "grasps": grasps,
    }
    index = {
        "format": "bingrasp.grasp_library_index",
        "version": "1.0",
        "objects": [{"object_id": "cube", "name": "4 cm cube", "file": "objects/cube.json", "num_grasps": len(grasps)}],
    }
    schemas.validate(doc, schemas.GRASP_LIBRARY_OBJECT, "fixture cube")
    schemas.validate(index, schemas.GRASP_LIBRARY_INDEX, "fixture index")
    (root / "objects" / "cube.json").write_text(json.dumps(doc))
    (root / "index.json").write_text(json.dumps(index))
    return root


FAST = [
    "render.engine='NONE'",
    "camera.intrinsics='custom'",
    "camera.width=160",
    "camera.height=120",
    "camera.fx=150.0",
    "camera.fy=150.0",
    "camera.cx=80.0",
    "camera.cy=60.0",
    "packaging.flips_count=[2, 4]",
    "packaging.crumpled_count=[0, 1]",
    "objects.total_count=[3, 5]",
    "physics.frame_cap=100",
]
"""Overrides that make a scene cost about a second: no RGB, 160 x 120, few bodies."""
