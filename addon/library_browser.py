"""The grasp library as the add-on shows it: lists, grasps of scene objects, imports.

Library objects brought into the scene carry two custom properties,
``bingrasp_object_id`` and ``bingrasp_library`` (the folder), so their grasps can be
drawn and checked later; the object's origin is the library object frame.
"""

from __future__ import annotations

import json
from pathlib import Path

import bpy
import numpy as np

from ..common.library import GraspLibrary, LibraryError, grasp_arrays
from ..scene.glyphs import glyph_batch, quality_colour, reason_colour
from . import mesh_io

OBJECT_ID_PROP = "bingrasp_object_id"
LIBRARY_PROP = "bingrasp_library"
REACHABILITY_PROP = "bingrasp_reachability"  # JSON {grasp_id: reason or null}, written by the reachability check


def open_library(library_dir: str) -> GraspLibrary:
    """Open a library folder given as a Blender path (``//`` relative paths allowed)."""
    if not library_dir:
        raise LibraryError("no grasp library folder set; choose one in the BinGrasp panel or the add-on preferences")
    return GraspLibrary(bpy.path.abspath(library_dir))


def refresh_objects(settings, library: GraspLibrary) -> int:
    """Fill ``settings.objects`` from the library index; returns the number of objects."""
    settings.objects.clear()
    for entry in library.entries():
        item = settings.objects.add()
        item.name = entry.name
        item.object_id = entry.object_id
        item.num_grasps = entry.num_grasps
        item.mean_quality = float(entry.mean_quality or 0.0)
    settings.grasps.clear()
    return len(settings.objects)


def reachability_of(obj) -> dict:
    """The reachability results stored on a scene object ({grasp_id: reason or None})."""
    raw = obj.get(REACHABILITY_PROP) if obj is not None else None
    try:
        return json.loads(raw) if raw else {}
    except (TypeError, json.JSONDecodeError):
        return {}


def fill_grasps(settings, library: GraspLibrary, object_id: str, reachability: dict | None = None) -> int:
    """Fill ``settings.grasps`` with one object's grasps; returns how many."""
    doc = library.load_object(object_id)
    settings.grasps.clear()
    reachability = reachability or {}
    for grasp in doc.get("grasps", []):
        item = settings.grasps.add()
        item.grasp_id = item.name = grasp["grasp_id"]
        item.quality = float(grasp["quality"])
        stats = grasp.get("stats", {})
        item.success_rate = float(stats.get("success_rate", 0.0))
        item.n_trials = int(stats.get("n_trials", 0))
        item.width_mm = 1000.0 * float(grasp["width_m"])
        reason = reachability.get(grasp["grasp_id"])
        item.reachable = reason is None
        item.reason = reason or ""
    return len(settings.grasps)


def add_object_to_scene(context, library: GraspLibrary, object_id: str):
    """Import a library object's mesh into the active collection, tagged with its id."""
    doc = library.load_object(object_id)
    obj = mesh_io.import_mesh(library.mesh_path(doc), doc.get("name", object_id))
    obj[OBJECT_ID_PROP] = object_id
    obj[LIBRARY_PROP] = str(library.root)
    obj.location = context.scene.cursor.location
    if obj.name not in context.collection.objects:
        for coll in list(obj.users_collection):
            coll.objects.unlink(obj)
        context.collection.objects.link(obj)
    return obj


def scene_glyphs(scene, settings, colour_by_reason: bool = False):
    """World-space glyph lines for every tagged object in ``scene`` (positions, colours).

    The grasp selected in the panel is highlighted on objects of the active library object.
    """
    libraries: dict = {}
    all_pos, all_col = [], []
    active_id = (
        settings.objects[settings.active_object_index].object_id if 0 <= settings.active_object_index < len(settings.objects) else None
    )
    active_grasp = (
        settings.grasps[settings.active_grasp_index].grasp_id if 0 <= settings.active_grasp_index < len(settings.grasps) else None
    )
    for obj in scene.objects:
        object_id = obj.get(OBJECT_ID_PROP)
        root = obj.get(LIBRARY_PROP)
        if not object_id or not root:
            continue
        try:
            library = libraries.get(root) or libraries.setdefault(root, GraspLibrary(root))
            arrays = grasp_arrays(library.load_object(object_id))
        except LibraryError:
            continue
        keep = arrays.quality >= settings.min_quality
        if not keep.any():
            continue
        reasons = reachability_of(obj)
        T_world_obj = np.array(obj.matrix_world)
        T_world_grasps = T_world_obj @ arrays.T_obj_grasp[keep]
        ids = [g for g, k in zip(arrays.grasp_ids, keep) if k]
        if colour_by_reason and reasons:
            colours = [reason_colour(reasons.get(g)) for g in ids]
        else:
            colours = [quality_colour(q) for q in arrays.quality[keep]]
        highlight = ids.index(active_grasp) if object_id == active_id and active_grasp in ids else None
        pos, col = glyph_batch(T_world_grasps, arrays.width_m[keep], colours, highlight)
        all_pos.append(pos)
        all_col.append(col)
    if not all_pos:
        return np.zeros((0, 3)), np.zeros((0, 4))
    return np.concatenate(all_pos), np.concatenate(all_col)


def simulation_inputs(context, settings, work_dir: Path) -> list:
    """Mesh files for the simulation: exported selected objects, a folder's files, or none (built-ins)."""
    if settings.sim_source == "BUILTIN":
        return []
    if settings.sim_source == "FILES":
        folder = Path(bpy.path.abspath(settings.sim_files_dir))
        if not folder.is_dir():
            raise FileNotFoundError(f"mesh folder {folder} does not exist; choose a folder of OBJ/STL/PLY/GLB/URDF files")
        files = sorted(p for p in folder.iterdir() if p.suffix.lower() in {".obj", ".stl", ".ply", ".glb", ".gltf", ".urdf", ".off"})
        if not files:
            raise FileNotFoundError(f"mesh folder {folder} holds no OBJ/STL/PLY/GLB/URDF files")
        return files
    selected = [ob for ob in context.selected_objects if ob.type == "MESH"]
    if not selected:
        raise ValueError("select one or more mesh objects to simulate (or choose Built-in / Mesh Files)")
    return mesh_io.export_mesh_objects(selected, work_dir)
