"""Triangle meshes as numpy arrays (no bpy): primitives, packaging pieces, OBJ reading and writing.

A mesh is ``(vertices (N, 3) float metres, faces (M, 3) int)`` with outward,
counter-clockwise faces. Random shapes take an explicit Generator.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..common.obj_format import parse_obj


def box(size) -> tuple[np.ndarray, np.ndarray]:
    """An axis-aligned box of edge lengths ``size`` (x, y, z) centred at the origin."""
    h = np.asarray(size, dtype=float) / 2.0
    v = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float) * h
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = []
    for a, b, c, d in quads:
        faces += [(a, b, c), (a, c, d)]
    return v, np.array(faces, dtype=np.int64)


def cylinder(radius: float, height: float, segments: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """A closed cylinder along z, centred at the origin."""
    ang = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    ring = np.stack([radius * np.cos(ang), radius * np.sin(ang)], axis=1)
    bottom = np.column_stack([ring, np.full(segments, -height / 2)])
    top = np.column_stack([ring, np.full(segments, height / 2)])
    v = np.vstack([bottom, top, [[0, 0, -height / 2], [0, 0, height / 2]]])
    cb, ct = 2 * segments, 2 * segments + 1
    faces = []
    for i in range(segments):
        j = (i + 1) % segments
        faces += [(i, j, segments + j), (i, segments + j, segments + i), (cb, j, i), (ct, segments + i, segments + j)]
    return v, np.array(faces, dtype=np.int64)


def icosphere(subdivisions: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """A unit icosphere."""
    t = (1.0 + 5**0.5) / 2.0
    v = [
        (-1, t, 0),
        (1, t, 0),
        (-1, -t, 0),
        (1, -t, 0),
        (0, -1, t),
        (0, 1, t),
        (0, -1, -t),
        (0, 1, -t),
        (t, 0, -1),
        (t, 0, 1),
        (-t, 0, -1),
        (-t, 0, 1),
    ]
    f = [
        (0, 11, 5),
        (0, 5, 1),
        (0, 1, 7),
        (0, 7, 10),
        (0, 10, 11),
        (1, 5, 9),
        (5, 11, 4),
        (11, 10, 2),
        (10, 7, 6),
        (7, 1, 8),
        (3, 9, 4),
        (3, 4, 2),
        (3, 2, 6),
        (3, 6, 8),
        (3, 8, 9),
        (4, 9, 5),
        (2, 4, 11),
        (6, 2, 10),
        (8, 6, 7),
        (9, 8, 1),
    ]
    verts = [np.array(p, dtype=float) / np.linalg.norm(p) for p in v]
    faces = f
    for _ in range(subdivisions):
        cache = {}

        def mid(a, b, cache=cache):
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = verts[a] + verts[b]
                verts.append(m / np.linalg.norm(m))
                cache[key] = len(verts) - 1
            return cache[key]

        new = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    return np.array(verts), np.array(faces, dtype=np.int64)


def crumpled_paper(size: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A crumpled paper ball about ``size`` metres across: a noisy, squashed icosphere."""
    v, f = icosphere(2)
    # a few random bumps and dents, then a random squash
    dirs = rng.normal(size=(7, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    amps = rng.uniform(-0.25, 0.2, size=7)
    r = 1.0 + (np.maximum(v @ dirs.T, 0.0) ** 3) @ amps + rng.uniform(-0.08, 0.08, size=len(v))
    squash = rng.uniform(0.6, 1.0, size=3)
    v = v * r[:, None] * squash * (size / 2.0)
    return v, f


def packing_flip(size: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A loose-fill "flip" (S-shaped foam/paper peanut) about ``size`` metres long."""
    length = size
    width = size * rng.uniform(0.35, 0.5)
    thick = size * rng.uniform(0.18, 0.28)
    n = 8
    s = np.linspace(-0.5, 0.5, n + 1)
    bend = size * rng.uniform(0.12, 0.22)
    centre_z = bend * np.sin(2 * np.pi * s)  # an S curve along x
    verts = []
    for x, z in zip(s * length, centre_z):
        for dy in (-width / 2, width / 2):
            for dz in (-thick / 2, thick / 2):
                verts.append((x, dy, z + dz))
    v = np.array(verts)
    faces = []
    for i in range(n):
        a = 4 * i
        b = a + 4
        # ring order per section: (y-,z-)0 (y-,z+)1 (y+,z-)2 (y+,z+)3
        for p, q in ((0, 1), (1, 3), (3, 2), (2, 0)):
            faces += [(a + p, b + p, b + q), (a + p, b + q, a + q)]
    faces += [(0, 1, 3), (0, 3, 2)]
    e = 4 * n
    faces += [(e + 0, e + 3, e + 1), (e + 0, e + 2, e + 3)]
    return v, np.array(faces, dtype=np.int64)


def read_obj(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of a Wavefront OBJ (``v`` and ``f`` lines; other records ignored)."""
    with open(path, encoding="utf-8", errors="replace") as handle:
        return parse_obj(handle.read(), str(path))


def obj_text(vertices: np.ndarray, faces: np.ndarray) -> str:
    """OBJ text of a triangle mesh (1-based indices, 6 decimals: micrometres)."""
    lines = ["# bingrasp mesh, metres"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in np.asarray(vertices, dtype=float)]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in np.asarray(faces, dtype=np.int64)]
    return "\n".join(lines) + "\n"


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Volume enclosed by a closed mesh (positive for outward faces)."""
    tri = np.asarray(vertices, dtype=float)[np.asarray(faces)]
    return float(np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0)


def body_volume(vertices, faces) -> float:
    """Volume (m^3) of a closed mesh; its bounding box when the mesh encloses none (0 without vertices)."""
    v = np.asarray(vertices, dtype=float)
    if not len(v):
        return 0.0
    vol = abs(signed_volume(v, np.asarray(faces)))
    return float(vol) if vol > 0 else float(np.prod(v.max(axis=0) - v.min(axis=0)))


def extrude(polygon_xy, height: float) -> tuple[np.ndarray, np.ndarray]:
    """A closed prism: the counter-clockwise polygon ``polygon_xy`` (K, 2), star-shaped from its first vertex, from z = 0 to ``height``."""
    p = np.asarray(polygon_xy, dtype=float)
    k = len(p)
    v = np.vstack([np.column_stack([p, np.zeros(k)]), np.column_stack([p, np.full(k, float(height))])])
    faces = []
    for i in range(1, k - 1):
        faces += [(0, i + 1, i), (k, k + i, k + i + 1)]  # bottom (facing down), top (facing up): fans from vertex 0
    for i in range(k):
        j = (i + 1) % k
        faces += [(i, j, k + j), (i, k + j, k + i)]
    return v, np.array(faces, dtype=np.int64)


def frustum(r_bottom: float, r_top: float, height: float, segments: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """A closed cone frustum along z (radii in metres), centred at the origin."""
    v, f = cylinder(1.0, height, segments)
    top = v[:, 2] > 0
    v[: segments * 2, :2] *= np.where(top[: segments * 2], r_top, r_bottom)[:, None]
    return v, f


def centred(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The mesh moved so its bounding box is centred on the origin (BOX collision shapes and radii need it)."""
    v = np.asarray(vertices, dtype=float)
    return v - (v.min(axis=0) + v.max(axis=0)) / 2, np.asarray(faces, dtype=np.int64)


def l_bracket(length: float, width: float, height: float, thickness: float) -> tuple[np.ndarray, np.ndarray]:
    """An L-shaped angle profile (legs ``length`` along x and ``width`` along y, ``thickness`` wide) extruded to ``height``."""
    t = min(thickness, 0.9 * length, 0.9 * width)
    return extrude([(0, 0), (length, 0), (length, t), (t, t), (t, width), (0, width)], height)


def wedge(length: float, width: float, height: float) -> tuple[np.ndarray, np.ndarray]:
    """A right-triangle prism: the triangle (0,0), (length,0), (0,width) extruded to ``height``."""
    return extrude([(0, 0), (length, 0), (0, width)], height)
