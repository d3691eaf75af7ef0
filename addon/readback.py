"""Reading a composed bin back from the user's file, and the reachability check on it (bpy).

* :func:`read_composed` reads a collection as it is now: every visible mesh (objects the
  artist moved or added included), its instance id and category from the tags
  :func:`compose.compose_bin` put on it (:data:`INSTANCE_PROP`, :data:`CATEGORY_PROP`,
  :data:`FLOOR_Z_PROP`), and the library objects as rigid instances.
* :func:`camera_spec` is the scene camera as an OpenCV camera.
* :func:`check_reachability` runs :func:`observation.reachability_records`, the farm's own
  verdict, on what :func:`read_composed` found.

:class:`ComposeError` lives here, the lower of this module and compose.py, which re-exports
it with the tags. Frames: world z up; ``T_world_cam`` is the OpenCV camera (common/frames.py).
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field

import bpy
import numpy as np

from ..common import frames
from ..common.library import GraspLibrary, LibraryError, grasp_arrays
from ..scene.config import SceneConfig
from ..scene.plan import CameraSpec, InstanceSpec
from ..scene.sensors import Intrinsics
from . import bl_build
from .library_browser import LIBRARY_PROP, OBJECT_ID_PROP, REACHABILITY_PROP
from .observation import observe, reachability_records

INSTANCE_PROP = "bingrasp_instance_id"
CATEGORY_PROP = "bingrasp_category"
FLOOR_Z_PROP = "bingrasp_floor_z"  # carrier: inner floor height in the carrier's frame (m)
SCALE_TOLERANCE = 1e-4

__all__ = [
    "CATEGORY_PROP",
    "ComposeError",
    "ComposedScene",
    "FLOOR_Z_PROP",
    "INSTANCE_PROP",
    "ReachabilityResult",
    "camera_spec",
    "check_reachability",
    "intrinsics_from_camera",
    "read_composed",
]


class ComposeError(RuntimeError):
    """The file cannot be composed, checked or rendered as asked; the message says what to change."""


def intrinsics_from_camera(cam_data, render) -> Intrinsics:
    """Pinhole intrinsics of a Blender camera (the inverse of bl_build.build_camera; horizontal sensor fit)."""
    scale = render.resolution_percentage / 100.0
    width, height = int(round(render.resolution_x * scale)), int(round(render.resolution_y * scale))
    ycor = render.pixel_aspect_y / render.pixel_aspect_x
    sensor = cam_data.sensor_width if cam_data.sensor_fit != "VERTICAL" else cam_data.sensor_height * width / height
    fx = cam_data.lens * width / sensor
    cx = width / 2.0 - cam_data.shift_x * width
    cy = height / 2.0 + cam_data.shift_y * width / ycor
    return Intrinsics(fx, fx / ycor, cx, cy, width, height)


def camera_spec(scene) -> CameraSpec:
    """The scene camera as it is now, as an OpenCV camera."""
    cam = scene.camera
    if cam is None or cam.type != "CAMERA":
        raise ComposeError(f"scene {scene.name!r} has no camera; compose a bin first (it adds one) or set the scene camera")
    T_world_blcam = _rigid(bl_build.from_matrix(cam.matrix_world))
    T_world_cam = T_world_blcam @ frames.invert(frames.T_BLENDERCAM_OPENCV)
    return CameraSpec(intrinsics_from_camera(cam.data, scene.render), T_world_cam, None, cam.data.clip_start, cam.data.clip_end)


def _rigid(T: np.ndarray) -> np.ndarray:
    """The rotation and translation of a 4x4 matrix, scale and shear removed."""
    u, _, vt = np.linalg.svd(T[:3, :3])
    R = u @ vt
    if np.linalg.det(R) < 0:
        R = u @ np.diag([1.0, 1.0, -1.0]) @ vt
    return frames.make_transform(R, T[:3, 3])


def _mesh_arrays(obj, depsgraph):
    """Triangles of an object's evaluated mesh, in its own frame."""
    evaluated = obj.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    try:
        mesh.calc_loop_triangles()
        verts = np.empty(len(mesh.vertices) * 3)
        mesh.vertices.foreach_get("co", verts)
        tris = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int64)
        mesh.loop_triangles.foreach_get("vertices", tris)
    finally:
        evaluated.to_mesh_clear()
    return verts.reshape(-1, 3), tris.reshape(-1, 3)


@dataclass
class ComposedScene:
    """A composed collection read back: bodies for the rays, object instances, categories, the carrier floor."""

    bodies: list  # (instance id, vertices, faces, T_world)
    instances: list  # InstanceSpec of library objects (rigid T_world_obj)
    categories: dict
    objects_by_id: dict  # instance id -> Blender object
    floor_z: float
    carrier_id: int
    warnings: list = field(default_factory=list)


def read_composed(collection, depsgraph) -> ComposedScene:
    """Every visible mesh in ``collection`` as it is now; duplicates and untagged meshes get fresh instance ids."""
    meshes = sorted((o for o in collection.all_objects if o.type == "MESH" and not o.hide_render), key=lambda o: o.name)
    tagged = [int(o[INSTANCE_PROP]) for o in meshes if o.get(INSTANCE_PROP) is not None]
    next_id = max(tagged, default=0) + 1
    used, bodies, instances, categories, by_id, warnings = set(), [], [], {}, {}, []
    floor_z, carrier_id = -np.inf, -1
    for obj in meshes:
        iid = obj.get(INSTANCE_PROP)
        if iid is None or int(iid) in used:
            iid, next_id = next_id, next_id + 1
        iid = int(iid)
        used.add(iid)
        category = obj.get(CATEGORY_PROP) or ("object" if obj.get(OBJECT_ID_PROP) else "obstacle")
        verts, faces = _mesh_arrays(obj, depsgraph)
        if not len(faces):
            continue
        T = bl_build.from_matrix(obj.matrix_world)
        bodies.append((iid, verts, faces, T))
        categories[iid], by_id[iid] = category, obj
        if category == "carrier":
            floor_z, carrier_id = float(frames.transform_points(T, [[0.0, 0.0, float(obj.get(FLOOR_Z_PROP, 0.0))]])[0, 2]), iid
        if category == "object" and obj.get(OBJECT_ID_PROP):
            rigid = _rigid(T)
            if np.abs(T[:3, :3] - rigid[:3, :3]).max() > SCALE_TOLERANCE:
                warnings.append(f"{obj.name} is scaled; its library grasps are for the unscaled object (apply no scale to library objects)")
            instances.append(InstanceSpec(iid, "object", str(obj[OBJECT_ID_PROP]), str(obj[OBJECT_ID_PROP]), 0, verts, faces, rigid))
    if not bodies:
        raise ComposeError(f"collection {collection.name!r} holds no visible mesh; compose a bin first")
    return ComposedScene(bodies, instances, categories, by_id, floor_z, carrier_id, warnings)


def _ground_is_flat(bodies) -> bool:
    for iid, verts, _, T in bodies:
        if iid == 0:
            z = frames.transform_points(T, verts)[:, 2]
            return bool(np.ptp(z) < 1e-9)
    return False


@dataclass(frozen=True)
class _LibraryObject:
    grasps: object
    gripper: dict


@dataclass
class ReachabilityResult:
    objects: int
    grasps: int
    reachable: int
    reasons: Counter
    warnings: list


def check_reachability(collection, config: SceneConfig, scene=None) -> ReachabilityResult:
    """Check every library grasp of every object in ``collection`` at its current pose; store
    ``{grasp_id: reason or None}`` as JSON in each object's ``bingrasp_reachability``."""
    from .bl_raycast import SceneRays

    scene = scene or bpy.context.scene
    camera = camera_spec(scene)
    with bpy.context.temp_override(scene=scene, view_layer=scene.view_layers[0]):
        bpy.context.view_layer.update()
        composed = read_composed(collection, bpy.context.evaluated_depsgraph_get())
    if not composed.instances:
        raise ComposeError(
            f"collection {collection.name!r} holds no library object (objects carry '{OBJECT_ID_PROP}'); compose a bin first"
        )
    blocks = config.packaging.blocks_grasps
    transparent = [] if blocks else [i for i, c in composed.categories.items() if c == "packaging"]
    rays = SceneRays(composed.bodies, transparent_ids=transparent, ground_id=0 if _ground_is_flat(composed.bodies) else None)
    visible = observe(rays, camera, [_IdOnly(i) for i in composed.categories if i != 0]).visible_ids
    warnings = list(composed.warnings)
    by_library: dict = {}
    for inst in composed.instances:
        by_library.setdefault(composed.objects_by_id[inst.instance_id].get(LIBRARY_PROP, ""), []).append(inst)
    results: dict = {}
    for root, instances in by_library.items():
        try:
            library = GraspLibrary(root)
        except LibraryError as err:
            warnings.append(f"{', '.join(composed.objects_by_id[i.instance_id].name for i in instances)}: {err}")
            continue
        scene_objects = {}
        for object_id in sorted({i.object_id for i in instances}):
            try:
                doc = library.load_object(object_id)
                scene_objects[object_id] = _LibraryObject(grasp_arrays(doc), dict(doc.get("gripper") or {}))
            except LibraryError as err:
                warnings.append(str(err))
        records = reachability_records(
            config.reachability, scene_objects, instances, composed.categories, composed.floor_z, composed.carrier_id, camera, rays, visible
        )
        for rec in records:
            results.setdefault(rec["instance_id"], {})[rec["grasp_id"]] = rec["reason"]
    reasons = Counter()
    for iid, verdicts in results.items():
        composed.objects_by_id[iid][REACHABILITY_PROP] = json.dumps(verdicts)
        reasons.update(r or "reachable" for r in verdicts.values())
    n = sum(reasons.values())
    return ReachabilityResult(len(results), n, reasons.get("reachable", 0), reasons, warnings)


@dataclass(frozen=True)
class _IdOnly:
    instance_id: int
