"""One triangle mesh from a URDF's links, in metres: by default the visual geometry (the true surface; else the
collision geometry), or only the collision geometry (what PyBullet collides with: the picking benchmark's objects).

Handles ``<mesh filename scale>``, ``<box>``, ``<cylinder>``, ``<sphere>`` with
their ``<origin>``; joints are taken at zero. ``package://`` and relative file
names resolve against the URDF's folder (and, for ``package://``, its parents).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation


def _origin(el) -> np.ndarray:
    T = np.eye(4)
    o = el.find("origin") if el is not None else None
    if o is not None:
        xyz = [float(v) for v in o.get("xyz", "0 0 0").split()]
        rpy = [float(v) for v in o.get("rpy", "0 0 0").split()]
        T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
        T[:3, 3] = xyz
    return T


def _resolve(urdf: Path, filename: str) -> Path:
    if filename.startswith("package://"):
        rel = filename[len("package://") :]
        for base in [urdf.parent, *urdf.parents]:
            for candidate in (base / rel, base / rel.split("/", 1)[-1]):
                if candidate.is_file():
                    return candidate
        raise FileNotFoundError(f"{urdf}: cannot resolve {filename}")
    path = Path(filename)
    return path if path.is_absolute() else urdf.parent / path


def _geometry(urdf: Path, geom) -> trimesh.Trimesh | None:
    child = list(geom)[0] if len(geom) else None
    if child is None:
        return None
    if child.tag == "mesh":
        mesh = trimesh.load(str(_resolve(urdf, child.get("filename"))), force="mesh", process=False)
        scale = [float(v) for v in child.get("scale", "1 1 1").split()]
        mesh.apply_transform(np.diag([*scale, 1.0]))
        return mesh
    if child.tag == "box":
        return trimesh.creation.box([float(v) for v in child.get("size").split()])
    if child.tag == "cylinder":
        return trimesh.creation.cylinder(float(child.get("radius")), float(child.get("length")), sections=32)
    if child.tag == "sphere":
        return trimesh.creation.icosphere(3, float(child.get("radius")))
    return None


GEOMETRY_TAGS = ("visual", "collision")


def load_urdf_mesh(path: str | Path, geometry: tuple = GEOMETRY_TAGS) -> trimesh.Trimesh:
    """All links' geometry of the URDF at ``path`` joined into one mesh (metres, each part in its link frame: scale, then origin).

    ``geometry``: the tags read, in order; per link the first tag it has wins: ("visual", "collision") the true
    surface (the library's objects), ("collision",) what PyBullet collides with (sim/picking/plan_bins.py).
    """
    from .meshes import MeshError

    unknown = [tag for tag in geometry if tag not in GEOMETRY_TAGS]
    if unknown or not geometry:
        raise ValueError(f"geometry {tuple(geometry)!r}: name one or both of {GEOMETRY_TAGS}")
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as err:
        raise MeshError(f"{path}: not valid URDF XML ({err})") from None
    parts = []
    for link in root.iter("link"):
        for tag in geometry:
            elements = link.findall(tag)
            found = []
            for el in elements:
                geom = el.find("geometry")
                if geom is None:
                    continue
                try:
                    mesh = _geometry(path, geom)
                except Exception as err:
                    raise MeshError(f"{path}: link {link.get('name')!r} {tag} geometry unreadable ({err})") from None
                if mesh is not None:
                    mesh.apply_transform(_origin(el))
                    found.append(mesh)
            if found:
                parts.extend(found)
                break
    if not parts:
        raise MeshError(f"{path}: the URDF has no {' or '.join(geometry)} mesh, box, cylinder or sphere geometry")
    return trimesh.util.concatenate(parts)
