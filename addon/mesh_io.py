"""Moving meshes between Blender and files: library meshes in, selected objects out.

Library meshes are in metres (the grasp library's ``mesh.path``); exported objects are
written as OBJ in metres with the object's scale applied (location and rotation are
not: the grasp library works in the object frame).
"""

from __future__ import annotations

import re
from pathlib import Path

import bpy
import numpy as np

IMPORTERS = {
    ".obj": lambda path: bpy.ops.wm.obj_import(filepath=path, forward_axis="Y", up_axis="Z"),
    ".ply": lambda path: bpy.ops.wm.ply_import(filepath=path, forward_axis="Y", up_axis="Z"),
    ".stl": lambda path: bpy.ops.wm.stl_import(filepath=path, forward_axis="Y", up_axis="Z"),
}


def safe_name(name: str) -> str:
    """A file-name-safe version of an object name."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("._") or "object"


def import_mesh(path: Path, name: str):
    """Import a mesh file as one new object called ``name`` (axes as in the file: +z up)."""
    importer = IMPORTERS.get(path.suffix.lower())
    if importer is None:
        raise ValueError(f"{path}: cannot import {path.suffix} meshes into Blender; use OBJ, PLY or STL")
    before = set(bpy.data.objects)
    result = importer(str(path))
    new = [ob for ob in bpy.data.objects if ob not in before]
    if "FINISHED" not in result or not new:
        raise ValueError(f"{path}: Blender could not import the mesh")
    obj = new[0]
    for extra in new[1:]:
        bpy.data.objects.remove(extra, do_unlink=True)
    obj.name = name
    return obj


def write_obj(obj, path: Path, depsgraph=None) -> Path:
    """Write ``obj``'s evaluated mesh (modifiers applied) as a triangulated OBJ in metres."""
    depsgraph = depsgraph or bpy.context.evaluated_depsgraph_get()
    evaluated = obj.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    try:
        mesh.calc_loop_triangles()
        verts = np.empty(len(mesh.vertices) * 3, dtype=np.float64)
        mesh.vertices.foreach_get("co", verts)
        verts = verts.reshape(-1, 3) * np.asarray(obj.matrix_world.to_scale())
        tris = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int64)
        mesh.loop_triangles.foreach_get("vertices", tris)
        tris = tris.reshape(-1, 3)
    finally:
        evaluated.to_mesh_clear()
    if len(tris) == 0:
        raise ValueError(f"object {obj.name!r} has no faces; only solid meshes can be simulated")
    lines = [f"# {obj.name} exported by bingrasp, metres"]
    lines += [f"v {x:.7g} {y:.7g} {z:.7g}" for x, y, z in verts]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in tris]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def export_mesh_objects(objects, folder: Path) -> list:
    """Write each mesh object of ``objects`` to ``folder/<name>.obj``; returns the paths."""
    paths = []
    for obj in objects:
        if obj.type != "MESH":
            continue
        paths.append(write_obj(obj, Path(folder) / f"{safe_name(obj.name)}.obj"))
    return paths
