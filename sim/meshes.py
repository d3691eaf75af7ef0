"""Reading, validating and repairing object meshes (OBJ, STL, PLY, GLB/GLTF, URDF) in a declared unit.

:func:`load_object_mesh` returns the mesh in metres in the file's own frame (the
object frame of the library), with the repairs that were applied. What cannot be
simulated raises :class:`MeshError` naming the file and the reason; what is safe to
repair is repaired (merged vertices, consistent normals, small holes filled). A
mesh that stays open is kept: the dynamics use convex parts and the mass comes
from the hull, so it is handled, not refused.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from .config import UNITS, ObjectsConfig
from .urdf_mesh import load_urdf_mesh

SUFFIXES = {".obj", ".stl", ".ply", ".glb", ".gltf", ".off", ".urdf"}


class MeshError(ValueError):
    """A mesh cannot be simulated; the message names the file and the reason."""


@dataclass
class ObjectMesh:
    """A validated mesh in metres (object frame = the file's frame)."""

    name: str
    source: str
    mesh: trimesh.Trimesh
    unit: str
    scale_to_m: float
    source_sha256: str
    repairs: list = field(default_factory=list)

    @property
    def watertight(self) -> bool:
        return bool(self.mesh.is_watertight)

    def volume_m3(self) -> float:
        """Enclosed volume; the hull's volume for an open mesh."""
        if self.mesh.is_watertight and self.mesh.volume > 0:
            return float(self.mesh.volume)
        return float(self.mesh.convex_hull.volume)


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as handle:
        for chunk in iter(lambda: handle.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def mesh_sha256(mesh: trimesh.Trimesh) -> str:
    """Hash of the geometry itself (vertices rounded to 0.1 um, faces)."""
    h = hashlib.sha256()
    h.update(np.round(np.asarray(mesh.vertices, dtype=np.float64), 7).tobytes())
    h.update(np.asarray(mesh.faces, dtype=np.int64).tobytes())
    return h.hexdigest()


def _read(path: Path) -> trimesh.Trimesh:
    suffix = path.suffix.lower()
    if suffix == ".urdf":
        return load_urdf_mesh(path)
    try:
        loaded = trimesh.load(str(path), force="mesh", process=False)
    except Exception as err:  # trimesh raises many types for unreadable files
        raise MeshError(
            f"{path}: unreadable as {suffix[1:].upper()} ({type(err).__name__}: {err}); export it again as OBJ, STL, PLY or GLB"
        ) from None
    if not isinstance(loaded, trimesh.Trimesh):
        raise MeshError(f"{path}: holds no triangle mesh (got {type(loaded).__name__}); export the object's surface as a mesh")
    return loaded


def unit_hint(max_extent_m: float, scale_to_m: float, cfg: ObjectsConfig, stroke_m: float) -> str:
    """Advice on ``--unit`` for a mesh whose largest extent is implausible: the units that would make it graspable."""
    raw = max_extent_m / scale_to_m  # in the file's own numbers
    fits = [u for u, s in UNITS.items() if cfg.min_size_m <= raw * s <= cfg.max_size_factor * stroke_m * 3]
    fits.sort(key=lambda u: abs(np.log(raw * UNITS[u] / 0.05)))  # the likeliest first: nearest a 5 cm object
    declared = next((u for u, s in UNITS.items() if s == scale_to_m), "m")
    if not fits:
        return f"no unit makes it a graspable size (the file's numbers span {raw:g}); check the geometry"
    return (
        f"read in {declared!r} it is {max_extent_m * 1000:.3g} mm across; if the file is in "
        + " or ".join(repr(u) for u in fits)
        + f", pass --unit {fits[0]}"
    )


def _describe_empty(mesh: trimesh.Trimesh, where: str) -> str:
    n_v, n_f = len(mesh.vertices), len(mesh.faces)
    if n_v == 0 and n_f == 0:
        return (
            f"{where}: no vertices or faces could be read (is it really {Path(where).suffix[1:].upper() or 'a mesh'}? "
            "random or binary bytes read as text give nothing); export the object again as OBJ, STL, PLY or GLB"
        )
    return f"{where}: only {n_v} vertices and no face, not a solid; export the object's surface as a closed mesh"


def validate_and_repair(
    mesh: trimesh.Trimesh, where: str, cfg: ObjectsConfig, stroke_m: float, scale_to_m: float = 1.0
) -> tuple[trimesh.Trimesh, list]:
    """Check a mesh (metres; ``scale_to_m`` the file unit's, for advice) and apply the safe repairs; returns the mesh and the repairs made."""
    repairs = []
    if len(mesh.faces) == 0 or len(mesh.vertices) < 3:
        raise MeshError(_describe_empty(mesh, where))
    if not np.isfinite(mesh.vertices).all():
        raise MeshError(f"{where}: the mesh has NaN or infinite vertex coordinates; repair it in a mesh editor")
    n_vertices, n_faces = len(mesh.vertices), len(mesh.faces)
    mesh = mesh.copy()
    mesh.merge_vertices()
    if len(mesh.vertices) < n_vertices:
        repairs.append(f"merged {n_vertices - len(mesh.vertices)} duplicate vertices")
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.update_faces(mesh.unique_faces())
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) < n_faces:
        repairs.append(f"removed {n_faces - len(mesh.faces)} degenerate or duplicate faces")
    if len(mesh.faces) == 0:
        raise MeshError(f"{where}: every face is degenerate (zero area); the mesh is empty")
    extents = mesh.extents
    if float(np.max(extents)) < cfg.min_size_m:
        raise MeshError(
            f"{where}: only {np.max(extents) * 1000:.3g} mm across, smaller than the {cfg.min_size_m * 1000:g} mm minimum; "
            + unit_hint(float(np.max(extents)), scale_to_m, cfg, stroke_m)
        )
    if float(np.min(extents)) < cfg.min_size_m * 0.25 or mesh.convex_hull.volume <= 1e-12:
        raise MeshError(
            f"{where}: zero volume (extents {np.round(extents, 5).tolist()} m, {len(mesh.faces)} face(s)); a flat or line-like "
            "mesh (a single triangle, a plane) cannot be grasped; export the object as a closed solid"
        )
    if float(np.min(extents)) > cfg.max_size_factor * stroke_m:
        raise MeshError(
            f"{where}: far too large for the gripper (smallest extent {np.min(extents):.3f} m, stroke {stroke_m:.3f} m); "
            + unit_hint(float(np.max(extents)), scale_to_m, cfg, stroke_m)
        )
    if not mesh.is_winding_consistent or not mesh.is_watertight:
        trimesh.repair.fix_winding(mesh)
    if not mesh.is_watertight:
        before = len(mesh.faces)
        try:
            trimesh.repair.fill_holes(mesh)
        except Exception:  # fill_holes needs networkx; an unfillable hole is not fatal
            pass
        if len(mesh.faces) > before:
            repairs.append(f"filled holes with {len(mesh.faces) - before} faces")
    trimesh.repair.fix_inversion(mesh)
    trimesh.repair.fix_normals(mesh)
    if not mesh.is_watertight:
        repairs.append("left open (not watertight): mass from the convex hull")
    return mesh, repairs


def load_object_mesh(path: str | Path, cfg: ObjectsConfig, stroke_m: float, unit: str | None = None, name: str | None = None) -> ObjectMesh:
    """Read ``path`` in ``unit`` (default ``cfg.unit``), scale to metres, validate and repair."""
    path = Path(path)
    unit = unit or cfg.unit
    if unit not in UNITS:
        raise MeshError(f"{path}: unit {unit!r} unknown; use one of {', '.join(UNITS)}")
    if path.is_dir():
        raise MeshError(f"{path}: is a folder, not a mesh file; pass the mesh file(s) inside it")
    if not path.is_file():
        raise MeshError(f"{path}: file not found; check the path")
    if path.stat().st_size == 0:
        raise MeshError(f"{path}: the file is empty (0 bytes); export the object again")
    if path.suffix.lower() not in SUFFIXES:
        raise MeshError(f"{path}: unsupported file type {path.suffix!r}; use one of {', '.join(sorted(SUFFIXES))}")
    mesh = _read(path)
    scale = UNITS[unit]
    if scale != 1.0:
        mesh = mesh.copy()
        mesh.apply_scale(scale)
    mesh, repairs = validate_and_repair(mesh, str(path), cfg, stroke_m, scale)
    return ObjectMesh(name or path.stem, str(path), mesh, unit, scale, file_sha256(path), repairs)


def object_from_trimesh(mesh: trimesh.Trimesh, name: str, source: str, cfg: ObjectsConfig, stroke_m: float) -> ObjectMesh:
    """An :class:`ObjectMesh` from a mesh already in metres (the built-in objects)."""
    mesh, repairs = validate_and_repair(mesh, source, cfg, stroke_m)
    return ObjectMesh(name, source, mesh, "m", 1.0, mesh_sha256(mesh), repairs)
