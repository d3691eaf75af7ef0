"""A small, valid grasp library written by hand: a 40 mm cube with three known grasps."""

import hashlib
import json
from pathlib import Path

import numpy as np

from bingrasp.common import schemas

CUBE_OBJ = """# 40 mm cube centred on its origin, metres
v -0.02 -0.02 -0.02
v 0.02 -0.02 -0.02
v 0.02 0.02 -0.02
v -0.02 0.02 -0.02
v -0.02 -0.02 0.02
v 0.02 -0.02 0.02
v 0.02 0.02 0.02
v -0.02 0.02 0.02
f 1 3 2
f 1 4 3
f 5 6 7
f 5 7 8
f 1 2 6
f 1 6 5
f 2 3 7
f 2 7 6
f 3 4 8
f 3 8 7
f 4 1 5
f 4 5 8
"""


def top_down_grasp(yaw: float, z: float = 0.0) -> np.ndarray:
    """T_obj_grasp of a grasp approaching along -z of the object (from above), jaw yawed."""
    c, s = np.cos(yaw), np.sin(yaw)
    # grasp z (approach) = object -z; grasp y (closing) = (cos yaw, sin yaw, 0) rotated
    z_axis = np.array([0.0, 0.0, -1.0])
    y_axis = np.array([-s, c, 0.0])
    x_axis = np.cross(y_axis, z_axis)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x_axis, y_axis, z_axis])
    T[:3, 3] = [0.0, 0.0, z]
    return T


def write_cube_library(root: Path, qualities=(0.9, 0.5, 0.1)) -> Path:
    """Write the library under ``root``; returns ``root``. Validated against the schemas."""
    root = Path(root)
    (root / "meshes").mkdir(parents=True, exist_ok=True)
    (root / "objects").mkdir(exist_ok=True)
    mesh_path = root / "meshes" / "cube_40mm.obj"
    mesh_path.write_text(CUBE_OBJ)
    grasps = []
    for i, quality in enumerate(qualities):
        T = top_down_grasp(yaw=i * np.pi / 4)
        y = T[:3, 1]
        grasps.append(
            {
                "grasp_id": f"cube_40mm-g{i:04d}",
                "centre_index": 0,
                "approach": {"azimuth_rad": 0.0, "elevation_rad": -np.pi / 2, "roll_rad": i * np.pi / 4},
                "T_obj_grasp": T.tolist(),
                "width_m": 0.04,
                "contacts": [
                    {"point": (-0.02 * y).tolist(), "normal": (-y).tolist()},
                    {"point": (0.02 * y).tolist(), "normal": y.tolist()},
                ],
                "trials": [
                    {"success": k < round(10 * quality), "force_n": 20.0, "mass_kg": 0.1, "lateral_friction": 0.5} for k in range(10)
                ],
                "stats": {
                    "n_trials": 10,
                    "n_success": int(round(10 * quality)),
                    "success_rate": round(quality, 1),
                    "wilson_low": 0.0,
                    "wilson_high": 1.0,
                    "confidence": 0.95,
                },
                "quality": quality,
            }
        )
    obj = {
        "format": "bingrasp.grasp_library_object",
        "version": "1.0",
        "object_id": "cube_40mm",
        "name": "Cube 40 mm",
        "mesh": {
            "path": "meshes/cube_40mm.obj",
            "sha256": hashlib.sha256(CUBE_OBJ.encode()).hexdigest(),
            "unit": "m",
            "scale_to_m": 1.0,
            "extents_m": [0.04] * 3,
            "volume_m3": 6.4e-5,
            "watertight": True,
        },
        "gripper": {"name": "franka_panda", "stroke_m": 0.08},
        "skeleton": {"points": [[0.0, 0.0, 0.0]], "centres": [[0.0, 0.0, 0.0]]},
        "parameters": {"mass_kg": [0.05, 0.2], "force_n": [1.0, 70.0]},
        "seed": 0,
        "grasps": grasps,
    }
    index = {
        "format": "bingrasp.grasp_library_index",
        "version": "1.0",
        "objects": [
            {
                "object_id": "cube_40mm",
                "name": "Cube 40 mm",
                "file": "objects/cube_40mm.json",
                "num_grasps": len(grasps),
                "mean_quality": float(np.mean(qualities)),
            }
        ],
    }
    schemas.validate(obj, schemas.GRASP_LIBRARY_OBJECT, "cube_40mm.json")
    schemas.validate(index, schemas.GRASP_LIBRARY_INDEX, "index.json")
    (root / "objects" / "cube_40mm.json").write_text(json.dumps(obj))
    (root / "index.json").write_text(json.dumps(index))
    return root
