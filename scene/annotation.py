"""Building a scene's annotation (schemas/scene_annotation.schema.json) from plain arrays (no bpy).

The 2D grasp rectangles follow :mod:`bingrasp.common.rects` (the one home of their projection).
"""

from __future__ import annotations

import numpy as np

from ..common import frames
from ..common.dataset_layout import ANNOTATION_FORMAT
from ..common.rects import project_grasps
from ..common.schemas import FORMAT_VERSION, SCENE_ANNOTATION

FILES = {
    "rgb": "rgb.png",
    "depth": "depth.npy",
    "depth_png": "depth_mm.png",
    "instance_mask": "instances.png",
    "class_mask": "classes.png",
}


def instance_stats(instance_mask: np.ndarray, ids, unoccluded: dict) -> dict:
    """Per instance id: bbox [x, y, w, h] of the visible mask, visible pixel count and visible fraction."""
    counts = np.bincount(instance_mask.ravel().astype(np.int64), minlength=max(ids, default=0) + 1)
    out = {}
    for i in ids:
        n = int(counts[i]) if i < len(counts) else 0
        if n:
            rows, cols = np.nonzero(instance_mask == i)
            bbox = [int(cols.min()), int(rows.min()), int(cols.max() - cols.min() + 1), int(rows.max() - rows.min() + 1)]
        else:
            bbox = [0, 0, 0, 0]
        full = max(int(unoccluded.get(i, 0)), n)
        out[i] = {"bbox": bbox, "visible_pixels": n, "visible_fraction": float(n / full) if full else 0.0}
    return out


def _matrix(T) -> list:
    return [[float(x) for x in row] for row in np.asarray(T)]


def build_annotation(
    *,
    scene_index,
    scene_id,
    run_seed,
    scene_seed,
    versions,
    library,
    camera,
    class_names,
    carrier,
    packaging,
    lights,
    render,
    instances,
    stats,
    grasps,
    extra=None,
    sensor_files=None,
) -> dict:
    """The annotation document. ``instances``: InstanceSpec (settled); ``grasps``: list of per-grasp dicts from :func:`grasp_records`;
    ``sensor_files``: {sensor: file name} of the sensor readings written beside the depth (scene/sensor_depth.py)."""
    T_cam_world = frames.invert(camera.T_world_cam)
    inst_docs = []
    for inst in instances:
        s = stats[inst.instance_id]
        inst_docs.append(
            {
                "instance_id": int(inst.instance_id),
                "object_id": inst.object_id,
                "category": inst.category,
                "kind": inst.kind,
                "class_id": int(inst.class_id),
                "T_cam_obj": _matrix(T_cam_world @ inst.T_world_obj),
                "T_world_obj": _matrix(inst.T_world_obj),
                "bbox": s["bbox"],
                "visible_pixels": s["visible_pixels"],
                "visible_fraction": s["visible_fraction"],
                "mass_kg": float(inst.mass_kg),
                "material": {k: (list(v) if isinstance(v, tuple) else v) for k, v in inst.material.items()},
            }
        )
    doc = {
        "format": ANNOTATION_FORMAT,
        "version": FORMAT_VERSION[SCENE_ANNOTATION],
        "scene_id": scene_id,
        "scene_index": int(scene_index),
        "seed": int(run_seed),
        "scene_seed": int(scene_seed),
        "versions": versions,
        "library": library,
        "files": dict(FILES, depth_png_scale_m=float(render["depth_png_scale_m"])),
        "camera": camera.to_dict(),
        "classes": [{"id": i, "name": n} for i, n in enumerate(class_names)],
        "carrier": carrier,
        "packaging": packaging,
        "lights": lights,
        "render": render,
        "instances": inst_docs,
        "grasps": grasps,
    }
    if not render.get("rgb", True):
        doc["files"].pop("rgb")
    if sensor_files:
        doc["files"]["sensor_depth"] = dict(sensor_files)
    if extra:
        doc.update(extra)
    return doc


def grasp_records(T_cam_world, inst, object_grasps, T_world_grasp, verdict, K, jaw_m) -> list:
    """Annotation records of one instance's grasps (``object_grasps``: GraspArrays; ``verdict``: a slice of Verdict)."""
    T_cam_grasp = np.einsum("ij,njk->nik", T_cam_world, T_world_grasp)
    rect = project_grasps(K, T_cam_grasp, object_grasps.width_m, jaw_m)
    out = []
    for k, gid in enumerate(object_grasps.grasp_ids):
        low, high = object_grasps.wilson_low[k], object_grasps.wilson_high[k]
        sr = object_grasps.success_rate[k]
        rec = {
            "instance_id": int(inst.instance_id),
            "object_id": inst.object_id,
            "grasp_id": str(gid),
            "T_cam_grasp": _matrix(T_cam_grasp[k]),
            "width_m": float(object_grasps.width_m[k]),
            "quality": float(np.clip(object_grasps.quality[k], 0.0, 1.0)),
            "reachable": bool(verdict.reachable[k]),
            "reason": verdict.reason[k],
            "blocker_instance_id": verdict.blocker[k],
            "rect": {
                "center_px": [float(x) for x in rect["center_px"][k]],
                "angle_rad": float(rect["angle_rad"][k]),
                "width_px": float(rect["width_px"][k]),
                "jaw_px": float(rect["jaw_px"][k]),
            },
        }
        if np.isfinite(sr):
            rec["success_rate"] = float(sr)
        if np.isfinite(low) and np.isfinite(high):
            rec["success_interval"] = [float(low), float(high)]
        out.append(rec)
    return out
