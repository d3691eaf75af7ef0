"""Reading a grasp library folder (standard library and numpy only).

Layout (see schemas/grasp_library_*.schema.json)::

    LIBRARY/
      index.json             one entry per object
      objects/<object_id>.json
      meshes/<object_id>.<ext>

Every path read from a library file is resolved and checked to stay inside the
library folder before it is used. Every file read is validated against its schema
(common/schemas.py, no jsonschema needed): a missing, corrupt or invalid file raises
:class:`LibraryError` naming the file, the field and what to do about it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import schemas

INDEX_NAME = "index.json"
OBJECT_FORMAT = "bingrasp.grasp_library_object"
INDEX_FORMAT = "bingrasp.grasp_library_index"
SUPPORTED_MAJOR = "1"


class LibraryError(ValueError):
    """A grasp library (or one of its files) cannot be read; the message names the file and the fix."""


def resolve_inside(root: Path, relative: str, what: str) -> Path:
    """Resolve ``relative`` against ``root`` and refuse anything that leaves ``root``."""
    root = Path(root).resolve()
    if not isinstance(relative, str) or not relative or Path(relative).is_absolute():
        raise LibraryError(f"{what}: path {relative!r} must be relative to the library folder {root}")
    path = (root / relative).resolve()
    if root != path and root not in path.parents:
        raise LibraryError(f"{what}: path {relative!r} leaves the library folder {root}; refusing to read it")
    return path


_SCHEMA_OF = {OBJECT_FORMAT: schemas.GRASP_LIBRARY_OBJECT, INDEX_FORMAT: schemas.GRASP_LIBRARY_INDEX}


def read_json(path: Path, expected_format: str) -> dict:
    """Parse a library JSON file, check its format tag and major version, validate it against its schema."""
    path = Path(path)
    if path.is_dir():
        raise LibraryError(f"{path}: is a folder, not a {expected_format} file; pass the library folder, not a file inside it")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise LibraryError(f"{path}: file not found; rerun the grasp simulation to recreate it") from None
    except OSError as err:
        raise LibraryError(f"{path}: cannot be read ({err.strerror}); check its permissions") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise LibraryError(
            f"{path}: corrupt JSON ({err}); rerun the grasp simulation for this object (it moves the bad file aside to .json.unreadable)"
        ) from None
    if not isinstance(doc, dict) or doc.get("format") != expected_format:
        raise LibraryError(
            f"{path}: not a {expected_format} file (format tag is {doc.get('format') if isinstance(doc, dict) else type(doc).__name__!r})"
        )
    version = str(doc.get("version", ""))
    if version.split(".")[0] != SUPPORTED_MAJOR:
        raise LibraryError(
            f"{path}: format version {version!r} is not supported (this bingrasp reads {SUPPORTED_MAJOR}.x); upgrade bingrasp or regenerate the library"
        )
    problems = schemas.find_errors(doc, _SCHEMA_OF[expected_format])
    if problems:
        where, message = problems[0]
        more = f" (and {len(problems) - 1} more problem(s))" if len(problems) > 1 else ""
        fix = (
            "rerun the grasp simulation for this object (it redoes an invalid file) or correct the field"
            if expected_format == OBJECT_FORMAT
            else "rerun the grasp simulation into this folder to rebuild the index, or correct the field"
        )
        raise LibraryError(f"{path}: field {where}: {message}{more}; {fix}")
    return doc


@dataclass(frozen=True)
class LibraryEntry:
    """One object of the index."""

    object_id: str
    name: str
    file: str
    num_grasps: int
    mean_quality: float | None


@dataclass(frozen=True)
class GraspArrays:
    """An object's grasps as arrays, in the object frame (metres)."""

    grasp_ids: list
    T_obj_grasp: np.ndarray  # (N, 4, 4)
    width_m: np.ndarray  # (N,)
    quality: np.ndarray  # (N,)
    success_rate: np.ndarray  # (N,)
    wilson_low: np.ndarray  # (N,)
    wilson_high: np.ndarray  # (N,)
    contacts: np.ndarray  # (N, 2, 3)


class GraspLibrary:
    """A grasp library folder opened for reading."""

    def __init__(self, root: str | Path):
        self.root = Path(root).expanduser().resolve()
        if not self.root.is_dir():
            raise LibraryError(f"grasp library folder {self.root} does not exist; run `python -m bingrasp.sim run --out {self.root}` first")
        self.index = read_json(self.root / INDEX_NAME, INDEX_FORMAT)

    def entries(self) -> list[LibraryEntry]:
        """The objects listed in the index."""
        out = []
        for item in self.index.get("objects", []):
            out.append(
                LibraryEntry(
                    object_id=str(item["object_id"]),
                    name=str(item.get("name", item["object_id"])),
                    file=str(item["file"]),
                    num_grasps=int(item.get("num_grasps", 0)),
                    mean_quality=item.get("mean_quality"),
                )
            )
        return out

    def entry(self, object_id: str) -> LibraryEntry:
        for item in self.entries():
            if item.object_id == object_id:
                return item
        known = ", ".join(e.object_id for e in self.entries()) or "none"
        raise LibraryError(f"{self.root / INDEX_NAME}: no object {object_id!r} (known: {known})")

    def load_object(self, object_id: str) -> dict:
        """The parsed object file of ``object_id``."""
        entry = self.entry(object_id)
        path = resolve_inside(self.root, entry.file, f"{self.root / INDEX_NAME} object {object_id}")
        doc = read_json(path, OBJECT_FORMAT)
        if doc.get("object_id") != object_id:
            raise LibraryError(f"{path}: holds object {doc.get('object_id')!r}, the index says {object_id!r}; rebuild the index")
        return doc

    def mesh_path(self, obj: dict) -> Path:
        """The checked absolute path of an object's mesh file."""
        mesh = obj.get("mesh") or {}
        path = resolve_inside(self.root, mesh.get("path", ""), f"object {obj.get('object_id')} mesh")
        if not path.is_file():
            raise LibraryError(f"object {obj.get('object_id')}: mesh file {path} is missing; rerun the grasp simulation for it")
        return path


def grasp_arrays(obj: dict) -> GraspArrays:
    """Stack an object document's grasps into arrays."""
    grasps = obj.get("grasps", [])
    n = len(grasps)

    def column(key, default=np.nan):
        return np.array([g.get("stats", {}).get(key, default) for g in grasps], dtype=float).reshape(n)

    return GraspArrays(
        grasp_ids=[g["grasp_id"] for g in grasps],
        T_obj_grasp=np.array([g["T_obj_grasp"] for g in grasps], dtype=float).reshape(n, 4, 4),
        width_m=np.array([g["width_m"] for g in grasps], dtype=float).reshape(n),
        quality=np.array([g["quality"] for g in grasps], dtype=float).reshape(n),
        success_rate=column("success_rate"),
        wilson_low=column("wilson_low"),
        wilson_high=column("wilson_high"),
        contacts=np.array([[c["point"] for c in g["contacts"]] for g in grasps], dtype=float).reshape(n, 2, 3),
    )
