"""Wavefront OBJ text of triangle meshes, in and out (numpy and the standard library only).

Only ``v`` and ``f`` records are read (texture and normal indices are dropped,
negative indices count from the end, polygons are fanned into triangles); units are
whatever the file holds (bingrasp's library meshes are metres).
"""

from __future__ import annotations

import numpy as np


def parse_obj(text: str, source: str = "") -> tuple[np.ndarray, np.ndarray]:
    """Vertices (N, 3) float and triangles (M, 3) int64 of OBJ text; ``source`` names the file in errors."""
    where = f"{source}: " if source else ""
    verts, tris = [], []
    for line in text.splitlines():
        if line.startswith("v "):
            verts.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("f "):
            idx = []
            for token in line.split()[1:]:
                i = int(token.split("/")[0])
                idx.append(i - 1 if i > 0 else len(verts) + i)
            tris += [(idx[0], idx[k], idx[k + 1]) for k in range(1, len(idx) - 1)]
    if not verts or not tris:
        raise ValueError(f"{where}no vertices or faces in this OBJ file")
    v = np.array(verts, dtype=float).reshape(-1, 3)
    f = np.array(tris, dtype=np.int64).reshape(-1, 3)
    if f.min() < 0 or f.max() >= len(v):
        raise ValueError(f"{where}a face refers to a vertex that does not exist")
    return v, f
