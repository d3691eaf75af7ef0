"""The one plain triangle-mesh reader (numpy only): OBJ, STL, PLY in; binary PLY out.

For every side that may not import trimesh: the Blender add-on (library meshes without
Blender's importers), dataset/ (BOP models). Units are whatever the file holds; callers
scale by the library's ``scale_to_m``. The grasp simulation reads through trimesh (sim/meshes.py),
which also repairs meshes.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .obj_format import parse_obj


class MeshError(ValueError):
    """A mesh file cannot be read; the message names the file."""


@dataclass
class Mesh:
    """Triangle mesh: vertices (N, 3) float64, faces (M, 3) int64."""

    vertices: np.ndarray
    faces: np.ndarray

    def scaled(self, factor: float) -> Mesh:
        return Mesh(self.vertices * float(factor), self.faces.copy())

    def vertex_normals(self) -> np.ndarray:
        """Area-weighted unit vertex normals (N, 3)."""
        v, f = self.vertices, self.faces
        fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
        normals = np.zeros_like(v)
        for k in range(3):
            np.add.at(normals, f[:, k], fn)
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        return np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)

    def volume(self) -> float:
        """Enclosed volume (signed tetrahedra; meaningful for closed meshes)."""
        v = self.vertices[self.faces]
        return float(abs(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum()) / 6.0)

    def extents(self) -> np.ndarray:
        return self.vertices.max(axis=0) - self.vertices.min(axis=0)


def load_mesh(path: str | Path) -> Mesh:
    """Read an OBJ, STL (ASCII or binary) or PLY (ASCII or binary little endian) mesh."""
    path = Path(path)
    suffix = path.suffix.lower()
    try:
        data = path.read_bytes()
    except OSError as err:
        raise MeshError(f"{path}: cannot read mesh ({err.strerror or err})") from None
    try:
        if suffix == ".obj":
            mesh = _parse_obj(data.decode("utf-8", errors="replace"))
        elif suffix == ".stl":
            mesh = _parse_stl(data)
        elif suffix == ".ply":
            mesh = _parse_ply(data)
        else:
            raise MeshError(f"unsupported mesh type {suffix!r} (OBJ, STL and PLY are read)")
    except MeshError as err:
        raise MeshError(f"{path}: {err}") from None
    except (ValueError, IndexError, struct.error) as err:
        raise MeshError(f"{path}: malformed {suffix[1:].upper()} ({err})") from None
    if len(mesh.faces) == 0 or len(mesh.vertices) == 0:
        raise MeshError(f"{path}: mesh has no triangles")
    if mesh.faces.max() >= len(mesh.vertices) or mesh.faces.min() < 0:
        raise MeshError(f"{path}: face index out of range")
    return mesh


def _parse_obj(text: str) -> Mesh:
    return Mesh(*parse_obj(text))


def _parse_stl(data: bytes) -> Mesh:
    if len(data) >= 84:
        n = struct.unpack_from("<I", data, 80)[0]
        if len(data) == 84 + 50 * n:
            rec = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]), count=n, offset=84)
            tri = rec["v"].astype(float).reshape(-1, 3)
            return _weld(tri)
    text = data.decode("ascii", errors="replace")
    tri = [[float(x) for x in line.split()[1:4]] for line in text.splitlines() if line.strip().startswith("vertex")]
    if len(tri) % 3:
        raise MeshError("ASCII STL vertex count is not a multiple of 3")
    return _weld(np.array(tri, dtype=float).reshape(-1, 3))


def _weld(tri_vertices: np.ndarray) -> Mesh:
    unique, inverse = np.unique(tri_vertices, axis=0, return_inverse=True)
    return Mesh(unique, inverse.reshape(-1, 3).astype(np.int64))


_PLY_TYPES = {
    "char": "i1",
    "uchar": "u1",
    "short": "i2",
    "ushort": "u2",
    "int": "i4",
    "uint": "u4",
    "float": "f4",
    "double": "f8",
    "int8": "i1",
    "uint8": "u1",
    "int16": "i2",
    "uint16": "u2",
    "int32": "i4",
    "uint32": "u4",
    "float32": "f4",
    "float64": "f8",
}


def _parse_ply(data: bytes) -> Mesh:
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise MeshError("not a PLY file")
    body_start = data.index(b"\n", end) + 1
    header = data[:end].decode("ascii").splitlines()
    fmt, elements = None, []
    for line in header:
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "format":
            fmt = parts[1]
        elif parts[0] == "element":
            elements.append({"name": parts[1], "count": int(parts[2]), "props": []})
        elif parts[0] == "property":
            elements[-1]["props"].append(parts[1:])
    if fmt not in ("ascii", "binary_little_endian"):
        raise MeshError(f"PLY format {fmt!r} is not read (ascii, binary_little_endian)")
    verts = faces = None
    if fmt == "ascii":
        tokens = data[body_start:].decode("ascii").split()
        pos = 0
        for el in elements:
            rows = []
            for _ in range(el["count"]):
                row = []
                for prop in el["props"]:
                    if prop[0] == "list":
                        k = int(tokens[pos])
                        row.append([float(t) for t in tokens[pos + 1 : pos + 1 + k]])
                        pos += 1 + k
                    else:
                        row.append(float(tokens[pos]))
                        pos += 1
                rows.append(row)
            verts, faces = _ply_element(el, rows, verts, faces)
    else:
        pos = body_start
        for el in elements:
            rows = []
            scalar = all(p[0] != "list" for p in el["props"])
            if scalar:
                dtype = np.dtype([(p[1], "<" + _PLY_TYPES[p[0]]) for p in el["props"]])
                arr = np.frombuffer(data, dtype=dtype, count=el["count"], offset=pos)
                pos += dtype.itemsize * el["count"]
                rows = [[arr[p[1]][i] for p in el["props"]] for i in range(len(arr))] if el["name"] != "vertex" else arr
            else:
                for _ in range(el["count"]):
                    row = []
                    for prop in el["props"]:
                        if prop[0] == "list":
                            ct, it = np.dtype("<" + _PLY_TYPES[prop[1]]), np.dtype("<" + _PLY_TYPES[prop[2]])
                            k = int(np.frombuffer(data, ct, 1, pos)[0])
                            pos += ct.itemsize
                            row.append(np.frombuffer(data, it, k, pos).tolist())
                            pos += it.itemsize * k
                        else:
                            dt = np.dtype("<" + _PLY_TYPES[prop[0]])
                            row.append(float(np.frombuffer(data, dt, 1, pos)[0]))
                            pos += dt.itemsize
                    rows.append(row)
            verts, faces = _ply_element(el, rows, verts, faces)
    if verts is None or faces is None:
        raise MeshError("PLY has no vertex or face element")
    return Mesh(verts, faces)


def _ply_element(el, rows, verts, faces):
    names = [p[-1] for p in el["props"]]
    if el["name"] == "vertex":
        if isinstance(rows, np.ndarray):
            verts = np.stack([rows["x"], rows["y"], rows["z"]], axis=1).astype(float)
        else:
            ix = [names.index(a) for a in ("x", "y", "z")]
            verts = np.array([[r[i] for i in ix] for r in rows], dtype=float).reshape(-1, 3)
    elif el["name"] == "face":
        li = next(i for i, p in enumerate(el["props"]) if p[0] == "list")
        tris = []
        for r in rows:
            idx = [int(x) for x in r[li]]
            tris += [[idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1)]
        faces = np.array(tris, dtype=np.int64).reshape(-1, 3)
    return verts, faces


def ply_bytes(mesh: Mesh, comment: str = "") -> bytes:
    """Binary little-endian PLY with x y z nx ny nz (float) and triangle faces."""
    normals = mesh.vertex_normals()
    lines = ["ply", "format binary_little_endian 1.0"]
    if comment:
        lines.append(f"comment {comment}")
    lines += [
        f"element vertex {len(mesh.vertices)}",
        "property float x",
        "property float y",
        "property float z",
        "property float nx",
        "property float ny",
        "property float nz",
        f"element face {len(mesh.faces)}",
        "property list uchar int vertex_indices",
        "end_header",
    ]
    head = ("\n".join(lines) + "\n").encode("ascii")
    vdata = np.hstack([mesh.vertices, normals]).astype("<f4").tobytes()
    fdt = np.dtype([("n", "u1"), ("i", "<i4", 3)])
    frec = np.empty(len(mesh.faces), dtype=fdt)
    frec["n"] = 3
    frec["i"] = mesh.faces
    return head + vdata + frec.tobytes()


def diameter(points: np.ndarray, exact_up_to: int = 3000) -> float:
    """Largest distance between two points; exact on hull-extreme candidates for big clouds."""
    pts = np.unique(np.asarray(points, dtype=float), axis=0)
    if len(pts) > exact_up_to:
        k = 1000  # directions on a Fibonacci sphere; the extremes along them hold the diameter's ends
        i = np.arange(k) + 0.5
        phi = np.arccos(1 - 2 * i / k)
        theta = np.pi * (1 + 5**0.5) * i
        dirs = np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], axis=1)
        proj = pts @ dirs.T
        pts = pts[np.unique(np.concatenate([proj.argmax(axis=0), proj.argmin(axis=0)]))]
    best = 0.0
    for start in range(0, len(pts), 512):
        chunk = pts[start : start + 512]
        d = np.linalg.norm(chunk[:, None, :] - pts[None, :, :], axis=2)
        best = max(best, float(d.max()))
    return best
