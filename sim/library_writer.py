"""Writing a grasp library (the reader is common/library.py): object files, mesh copies, the index.

Every document is validated against its JSON Schema (schemas/grasp_library_*.json),
then written atomically. Nothing already in the library is lost without a word: an
object file that cannot be read is kept (never deleted), left out of the index and
listed in it under ``unreadable``; a rewrite over such a file first moves it aside to
``<object_id>.json.unreadable``; an object id already held by another source is refused
(:func:`id_clashes`). Layout::

    LIBRARY/index.json
    LIBRARY/objects/<object_id>.json
    LIBRARY/meshes/<object_id>.obj      (metres, object frame)
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from ..common import schemas
from ..common.atomic import write_bytes_atomic, write_json_atomic
from ..common.library import INDEX_FORMAT, INDEX_NAME, OBJECT_FORMAT, LibraryError, read_json
from ..common.version import __version__
from .meshes import file_sha256

OBJECTS_DIR = "objects"
MESHES_DIR = "meshes"


def generator_info() -> dict:
    return {"name": "bingrasp.sim", "version": __version__}


def _validate(doc: dict, name: str, source: str) -> None:
    schemas.validate(doc, name, source)


def _round(value, digits: int = 6):
    return np.round(np.asarray(value, dtype=float), digits).tolist()


def write_mesh_copy(root: Path, object_id: str, mesh: trimesh.Trimesh) -> tuple[str, str]:
    """Export ``mesh`` (metres) as OBJ under meshes/; returns (relative path, sha256 of the file)."""
    rel = f"{MESHES_DIR}/{object_id}.obj"
    data = trimesh.exchange.obj.export_obj(mesh, include_normals=False, include_texture=False, header=None)
    path = write_bytes_atomic(Path(root) / rel, data.encode("utf-8"))
    return rel, file_sha256(path)


def grasp_record(candidate, trials: list[dict], stats: dict, quality: float) -> dict:
    """One grasp entry of an object file."""
    return {
        "grasp_id": candidate.grasp_id,
        "centre_index": int(candidate.centre_index),
        "approach": {
            "azimuth_rad": round(candidate.azimuth_rad, 6),
            "elevation_rad": round(candidate.elevation_rad, 6),
            "roll_rad": round(candidate.roll_rad, 6),
        },
        "depth_offset_m": round(candidate.depth_offset_m, 6),
        "T_obj_grasp": _round(candidate.T_obj_grasp, 7),
        "width_m": round(float(candidate.width_m), 6),
        "open_width_m": round(float(candidate.open_width_m), 6),
        "contacts": [{"point": _round(p), "normal": _round(n, 5)} for p, n in zip(candidate.contact_points, candidate.contact_normals)],
        "antipodal_angle_rad": round(float(candidate.antipodal_angle_rad), 5),
        "trials": trials,
        "stats": stats,
        "quality": round(float(quality), 5),
    }


def write_object(root: Path, doc: dict) -> Path:
    """Validate and atomically write one object document; returns its path."""
    path = Path(root) / OBJECTS_DIR / f"{doc['object_id']}.json"
    _validate(doc, schemas.GRASP_LIBRARY_OBJECT, str(path))
    if path.is_file():
        try:
            read_json(path, OBJECT_FORMAT)
        except LibraryError:  # keep what cannot be read: the user may want to recover it
            aside, k = path.with_name(path.name + ".unreadable"), 2
            while aside.exists():  # never over an earlier one
                aside, k = path.with_name(f"{path.name}.unreadable{k}"), k + 1
            os.replace(path, aside)
    write_json_atomic(path, doc, indent=None)
    return path


def id_clashes(root: Path, jobs, source_sha256) -> list[str]:
    """Messages for jobs whose object id the library already holds from another source.

    ``jobs`` have ``object_id`` and ``source`` (a path or builtin:<name>);
    ``source_sha256(job)`` gives the sha256 of a job's source file, or None for a built-in.
    The same source string, or a file with the recorded source hash, is the same object.
    """
    out = []
    for job in jobs:
        doc = read_existing_object(root, job.object_id)
        if doc is None:
            continue
        mesh = doc.get("mesh", {})
        recorded = mesh.get("source", "")
        if recorded == job.source:
            continue
        sha = source_sha256(job)
        if sha is not None and sha == mesh.get("source_sha256"):
            continue
        path = Path(root) / OBJECTS_DIR / f"{job.object_id}.json"
        out.append(
            f"{job.source}: object id {job.object_id!r} is already taken in {path} by another mesh ({recorded or 'unknown source'}); "
            f"refusing to overwrite its grasps. Rename the file (its name is the id), simulate into another --out folder, "
            f"or delete {path} to replace it"
        )
    return out


def read_existing_object(root: Path, object_id: str) -> dict | None:
    """The object's document if a complete, readable one exists (else None)."""
    path = Path(root) / OBJECTS_DIR / f"{object_id}.json"
    if not path.is_file():
        return None
    try:
        return read_json(path, OBJECT_FORMAT)
    except LibraryError:
        return None


def index_entry(doc: dict) -> dict:
    q = [g["quality"] for g in doc["grasps"]]
    return {
        "object_id": doc["object_id"],
        "name": doc["name"],
        "file": f"{OBJECTS_DIR}/{doc['object_id']}.json",
        "num_grasps": len(doc["grasps"]),
        "mean_quality": round(float(np.mean(q)), 5) if q else None,
        "mesh_sha256": doc["mesh"]["sha256"],
        "source": doc["mesh"].get("source", ""),
    }


@dataclass(frozen=True)
class IndexWritten:
    """What :func:`write_index` wrote: the index path, the object ids in it, the unreadable object files left out."""

    path: Path
    object_ids: list = field(default_factory=list)
    unreadable: list = field(default_factory=list)  # [{"file": "objects/x.json", "reason": ...}]


def write_index(root: Path, failed: list[dict] | None = None) -> IndexWritten:
    """Rebuild index.json from the object files present (failures of this run listed); atomic.

    An object file that cannot be read is kept on disk, left out of the index and listed
    under ``unreadable`` with the reason (the caller warns about it).
    """
    root = Path(root)
    entries, unreadable = [], []
    for path in sorted((root / OBJECTS_DIR).glob("*.json")):
        try:
            doc = read_json(path, OBJECT_FORMAT)
        except LibraryError as err:
            unreadable.append({"file": f"{OBJECTS_DIR}/{path.name}", "reason": str(err)})
            continue
        entries.append(index_entry(doc))
    failed_ids = {e["source"] for e in entries}
    index = {
        "format": INDEX_FORMAT,
        "version": schemas.FORMAT_VERSION[schemas.GRASP_LIBRARY_INDEX],
        "generator": generator_info(),
        "objects": entries,
        "failed": [f for f in (failed or []) if f["source"] not in failed_ids],
        "unreadable": unreadable,
    }
    path = root / INDEX_NAME
    _validate(index, schemas.GRASP_LIBRARY_INDEX, str(path))
    write_json_atomic(path, index)
    return IndexWritten(path, [e["object_id"] for e in entries], unreadable)


def dumps_compact(doc: dict) -> str:
    return json.dumps(doc, separators=(",", ":"))
