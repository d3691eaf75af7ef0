"""Library objects as the scene needs them: mesh in metres, grasps as arrays, class id (no bpy).

Reads the grasp library only through ``common/library.py``. The object frame is the
mesh file's frame scaled by ``mesh.scale_to_m``; grasps are given in it.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..common import mesh_io
from ..common.library import GraspArrays, GraspLibrary, LibraryError, grasp_arrays
from . import shapes

BACKGROUND_CLASS = 0
CARRIER_CLASS = 1
PACKAGING_CLASS = 2
FIRST_OBJECT_CLASS = 3


@dataclass(frozen=True)
class SceneObject:
    """One library object ready to be instanced."""

    object_id: str
    name: str
    class_id: int
    vertices: np.ndarray  # (N, 3) metres, object frame
    faces: np.ndarray  # (M, 3)
    grasps: GraspArrays
    mesh_sha256: str
    gripper: dict

    @property
    def extents(self) -> np.ndarray:
        return self.vertices.max(axis=0) - self.vertices.min(axis=0)

    @property
    def radius(self) -> float:
        """Largest distance of a vertex from the object origin."""
        return float(np.linalg.norm(self.vertices, axis=1).max())

    @property
    def volume(self) -> float:
        return shapes.body_volume(self.vertices, self.faces)


PLAIN_MESH_SUFFIXES = (".obj", ".stl", ".ply")


def read_mesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of a library mesh (OBJ, STL, PLY; other formats need Blender's importers, bl_build)."""
    if path.suffix.lower() not in PLAIN_MESH_SUFFIXES:
        raise LibraryError(
            f"{path}: only OBJ, STL and PLY meshes are read without Blender; convert it, or load it with bl_build.import_mesh_file"
        )
    try:
        mesh = mesh_io.load_mesh(path)
    except mesh_io.MeshError as err:
        raise LibraryError(str(err)) from None
    return mesh.vertices, mesh.faces


def load_scene_objects(
    library: GraspLibrary, object_ids=(), mesh_reader=read_mesh, warn=print, skipped: list | None = None
) -> tuple[list[SceneObject], list[str]]:
    """The library's objects (``object_ids`` or all), and the class names by class id.

    Class ids follow the library index order, so they are the same in every scene of
    a run. An object whose files are broken (or that the index lists as unreadable) is
    reported through ``warn`` and skipped; ``skipped`` (if given) gets
    ``{"object_id", "reason"}`` for each, for the run's summary and dataset.json.
    """
    skipped = [] if skipped is None else skipped
    for item in library.index.get("unreadable", []):
        reason = f"{library.root / item['file']}: {item['reason']}"
        warn(f"skipping library object file {reason}")
        skipped.append({"object_id": Path(item["file"]).stem, "reason": reason})
    entries = library.entries()
    class_names = ["background", "carrier", "packaging"] + [e.object_id for e in entries]
    wanted = set(object_ids) if object_ids else None
    if wanted:
        unknown = wanted - {e.object_id for e in entries}
        if unknown:
            raise LibraryError(
                f"[objects] object_ids: {', '.join(sorted(unknown))} not in {library.root}; known: {', '.join(e.object_id for e in entries)}"
            )
    out = []
    for k, entry in enumerate(entries):
        if wanted and entry.object_id not in wanted:
            continue
        try:
            doc = library.load_object(entry.object_id)
            path = library.mesh_path(doc)
            verts, faces = mesh_reader(path)
            scale = float(doc["mesh"].get("scale_to_m", 1.0))
            sha = hashlib.sha256(path.read_bytes()).hexdigest()
            out.append(
                SceneObject(
                    object_id=entry.object_id,
                    name=entry.name,
                    class_id=FIRST_OBJECT_CLASS + k,
                    vertices=np.asarray(verts, dtype=float) * scale,
                    faces=np.asarray(faces, dtype=np.int64),
                    grasps=grasp_arrays(doc),
                    mesh_sha256=sha,
                    gripper=dict(doc.get("gripper") or {}),
                )
            )
        except (LibraryError, ValueError, KeyError, OSError) as err:
            warn(f"skipping library object {entry.object_id}: {err}")
            skipped.append({"object_id": entry.object_id, "reason": str(err)})
    if not out:
        raise LibraryError(f"{library.root}: no usable object; fix the files named above or rerun the grasp simulation")
    return out, class_names
