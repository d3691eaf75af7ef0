"""Convex parts of an object for the dynamics: the hull if the object is convex, else CoACD (or VHACD).

Parts are cached by a hash of the geometry and the decomposition settings under
``cache_dir/<hash>/part_NNN.obj`` (metres, object frame), so a rerun or another
library reuses them. A folder appears complete or not at all (written under a
temporary name, then renamed).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import trimesh

from .config import ObjectsConfig
from .sampling import distance_from_mean, farthest_point_indices

MANIFEST = "parts.json"


def is_convex_enough(mesh: trimesh.Trimesh, ratio: float) -> bool:
    """True when the mesh fills at least ``ratio`` of its convex hull."""
    hull = mesh.convex_hull.volume
    if not mesh.is_watertight or hull <= 0:
        return False
    return float(mesh.volume / hull) >= ratio


def simplify_hull(hull: trimesh.Trimesh, max_vertices: int) -> trimesh.Trimesh:
    """The hull of at most ``max_vertices`` of its vertices, spread by farthest-point sampling
    (contact tests cost grows with the hull's faces; the shape changes by well under a millimetre
    for objects of a few centimetres)."""
    v = np.asarray(hull.vertices, dtype=float)
    if len(v) <= max_vertices:
        return hull
    chosen = farthest_point_indices(v, max_vertices, first=int(np.argmax(distance_from_mean(v))))  # from the outermost
    return trimesh.convex.convex_hull(v[chosen])


def cache_key(mesh: trimesh.Trimesh, cfg: ObjectsConfig) -> str:
    h = hashlib.sha256()
    h.update(np.round(np.asarray(mesh.vertices, dtype=np.float64), 7).tobytes())
    h.update(np.asarray(mesh.faces, dtype=np.int64).tobytes())
    h.update(
        json.dumps(
            [
                cfg.decompose,
                cfg.decompose_threshold,
                cfg.max_parts,
                cfg.convex_ratio,
                cfg.decompose_resolution,
                cfg.decompose_mcts_iterations,
                cfg.max_hull_vertices,
            ]
        ).encode()
    )
    return h.hexdigest()[:32]


def _coacd_parts(mesh: trimesh.Trimesh, cfg: ObjectsConfig, seed: int) -> list[trimesh.Trimesh]:
    import coacd

    coacd.set_log_level("error")
    result = coacd.run_coacd(
        coacd.Mesh(np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)),
        threshold=cfg.decompose_threshold,
        max_convex_hull=cfg.max_parts,
        seed=seed,
        resolution=cfg.decompose_resolution,
        mcts_iterations=cfg.decompose_mcts_iterations,
        mcts_nodes=15,
        preprocess_resolution=40,
        max_ch_vertex=cfg.max_hull_vertices,
        decimate=True,
    )
    return [trimesh.Trimesh(v, f).convex_hull for v, f in result]


def _vhacd_parts(mesh: trimesh.Trimesh, cfg: ObjectsConfig, work: Path) -> list[trimesh.Trimesh]:
    from .bullet import pybullet

    src, out = work / "in.obj", work / "out.obj"
    mesh.export(src)
    pybullet.vhacd(str(src), str(out), str(work / "vhacd.log"), maxNumVerticesPerCH=64)
    loaded = trimesh.load(str(out), force="scene", process=False)
    geoms = list(loaded.geometry.values()) if isinstance(loaded, trimesh.Scene) else [loaded]
    return [g.convex_hull for g in geoms if len(g.faces) >= 4][: cfg.max_parts]


def convex_parts(mesh: trimesh.Trimesh, cfg: ObjectsConfig, cache_dir: str | Path, seed: int = 0) -> list[Path]:
    """Paths of the convex part OBJ files of ``mesh`` (metres), computed once per geometry."""
    cache_dir = Path(cache_dir)
    key = cache_key(mesh, cfg)
    folder = cache_dir / key
    manifest = folder / MANIFEST
    if manifest.is_file():
        names = json.loads(manifest.read_text(encoding="utf-8"))["parts"]
        paths = [folder / n for n in names]
        if all(p.is_file() for p in paths):
            return paths
    cache_dir.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{key}.", dir=cache_dir))
    try:
        if cfg.decompose == "hull" or is_convex_enough(mesh, cfg.convex_ratio):
            parts, method = [mesh.convex_hull], "hull"
        elif cfg.decompose == "vhacd":
            parts, method = _vhacd_parts(mesh, cfg, work), "vhacd"
        else:
            parts, method = _coacd_parts(mesh, cfg, seed), "coacd"
        parts = [p for p in parts if p.volume > 1e-12] or [mesh.convex_hull]
        parts = [simplify_hull(p, cfg.max_hull_vertices) for p in parts]
        names = []
        for i, part in enumerate(parts):
            name = f"part_{i:03d}.obj"
            part.export(work / name)
            names.append(name)
        (work / MANIFEST).write_text(json.dumps({"parts": names, "method": method}), encoding="utf-8")
        for scratch in ("in.obj", "out.obj", "vhacd.log"):
            (work / scratch).unlink(missing_ok=True)
        try:
            os.replace(work, folder)
        except OSError:  # another process finished first, or a stale folder is in the way
            if not manifest.is_file():
                shutil.rmtree(folder, ignore_errors=True)
                os.replace(work, folder)
    finally:
        if work.exists():
            shutil.rmtree(work, ignore_errors=True)
    return [folder / n for n in names]


def decomposition_method(parts: list[Path]) -> str:
    """The method recorded next to cached parts."""
    try:
        return json.loads((parts[0].parent / MANIFEST).read_text(encoding="utf-8"))["method"]
    except (OSError, KeyError, ValueError, IndexError):
        return "unknown"
