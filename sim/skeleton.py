"""Curve skeleton by Laplacian mesh contraction (Au et al. 2008) and k-means grasp centres.

The mesh is resampled to about ``target_vertices`` vertices, scaled to unit size,
and contracted by iterated constrained Laplacian smoothing: each round solves
``(W_L^2 L^T L + W_H^2) V' = W_H^2 V`` (scipy sparse LU) with the cotangent
Laplacian ``L`` of the current shape, then raises ``W_L`` by ``s_L`` and sets the
attraction weights from the shrinkage of each vertex's one-ring area. The
contracted vertices, thinned by farthest-point sampling, are the skeleton points
(object frame, metres). Their k-means centres are the grasp centres; the number of
clusters is the smallest that keeps every point within ``cluster_radius_m`` (by
default the finger width) of its centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import trimesh
from scipy.sparse.linalg import factorized
from sklearn.cluster import KMeans

from .config import SkeletonConfig
from .sampling import distance_from_mean, farthest_point_indices


@dataclass(frozen=True)
class Skeleton:
    points: np.ndarray  # (P, 3) object frame, metres
    centres: np.ndarray  # (K, 3)
    area_ratio: float  # contracted over original surface area
    iterations: int
    method: str = "laplacian_contraction_au2008+kmeans"


def resample(mesh: trimesh.Trimesh, target_vertices: int) -> trimesh.Trimesh:
    """A copy with about ``target_vertices`` evenly spread vertices (subdivided, then vertex-clustered)."""
    mesh = mesh.copy()
    edge = float(np.sqrt(4.0 * mesh.area / (2.0 * target_vertices * np.sqrt(3.0))))
    if len(mesh.vertices) < target_vertices or mesh.edges_unique_length.max() > 2 * edge:
        v, f = trimesh.remesh.subdivide_to_size(mesh.vertices, mesh.faces, max_edge=edge / 2, max_iter=12)
        mesh = trimesh.Trimesh(v, f, process=False)
        mesh.merge_vertices()
    # vertex clustering on a grid of the target edge length evens out slivers and dense regions
    key = np.floor((mesh.vertices - mesh.bounds[0]) / edge).astype(np.int64)
    _, inverse = np.unique(key, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    counts = np.bincount(inverse)
    verts = np.stack([np.bincount(inverse, weights=mesh.vertices[:, k]) for k in range(3)], axis=1) / counts[:, None]
    faces = inverse[mesh.faces]
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    mesh = trimesh.Trimesh(verts, faces[keep], process=False)
    mesh.update_faces(mesh.unique_faces())
    mesh.remove_unreferenced_vertices()
    return mesh


def cotangent_laplacian(V: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
    """Cotangent Laplacian with weights clamped to [0, 1e3] for robustness on degenerate shapes."""
    n = len(V)
    rows, cols, vals = [], [], []
    for k in range(3):
        i, j, o = F[:, (k + 1) % 3], F[:, (k + 2) % 3], F[:, k]
        a, b = V[i] - V[o], V[j] - V[o]
        cross = np.linalg.norm(np.cross(a, b), axis=1)
        cot = np.einsum("ij,ij->i", a, b) / np.maximum(cross, 1e-12)
        w = np.clip(0.5 * cot, 0.0, 1e3)
        rows += [i, j]
        cols += [j, i]
        vals += [w, w]
    W = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    W.sum_duplicates()
    return W - sp.diags(np.asarray(W.sum(axis=1)).ravel())


def one_ring_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    area = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    out = np.zeros(len(V))
    for k in range(3):
        np.add.at(out, F[:, k], area)
    return out


def contract(mesh: trimesh.Trimesh, cfg: SkeletonConfig) -> tuple[np.ndarray, float, int]:
    """Contracted vertex positions (metres), final area ratio and rounds used."""
    V0 = np.asarray(mesh.vertices, dtype=float)
    F = np.asarray(mesh.faces, dtype=np.int64)
    centre = V0.mean(axis=0)
    scale = float(np.linalg.norm(np.ptp(V0, axis=0))) or 1.0
    V = (V0 - centre) / scale
    ring0 = np.maximum(one_ring_areas(V, F), 1e-14)
    area0 = ring0.sum() / 3.0
    wl = cfg.initial_contraction_weight * np.sqrt(area0 / len(F))
    wh0 = np.full(len(V), cfg.attraction_weight)
    ratio, used = 1.0, 0
    for it in range(cfg.iterations):
        ring = np.maximum(one_ring_areas(V, F), 1e-14)
        wh = wh0 * np.sqrt(ring0 / ring)
        L = cotangent_laplacian(V, F)
        A = (wl * wl) * (L.T @ L) + sp.diags(wh * wh)
        try:
            solve = factorized(A.tocsc())
        except RuntimeError:  # singular system: stop with what we have
            break
        rhs = (wh * wh)[:, None] * V
        V_new = np.column_stack([solve(np.ascontiguousarray(rhs[:, k])) for k in range(3)])
        if not np.isfinite(V_new).all():
            break
        V = V_new
        used = it + 1
        ratio = float(one_ring_areas(V, F).sum() / 3.0 / area0)
        if ratio < cfg.stop_area_ratio:
            break
        wl *= cfg.contraction_gain
    return V * scale + centre, ratio, used


def farthest_points(points: np.ndarray, k: int) -> np.ndarray:
    """``k`` points spread over ``points`` by farthest-point sampling (deterministic)."""
    if len(points) <= k:
        return points.copy()
    return points[farthest_point_indices(points, k, first=int(np.argmin(distance_from_mean(points))))]  # from the centre


def cluster_centres(points: np.ndarray, radius_m: float, max_clusters: int, n_clusters: int, rng: np.random.Generator) -> np.ndarray:
    """k-means centres; k fixed by ``n_clusters`` or the smallest k with all points within ``radius_m``."""
    seed = int(rng.integers(0, 2**31 - 1))
    if n_clusters > 0:
        ks = [min(n_clusters, len(points))]
    else:
        ks = range(1, min(max_clusters, len(points)) + 1)
    centres = points.mean(axis=0, keepdims=True)
    for k in ks:
        if k == 1:
            centres = points.mean(axis=0, keepdims=True)
            labels = np.zeros(len(points), dtype=int)
        else:
            km = KMeans(n_clusters=k, n_init=4, random_state=seed).fit(points)
            centres, labels = km.cluster_centers_, km.labels_
        if np.max(np.linalg.norm(points - centres[labels], axis=1)) <= radius_m:
            break
    return np.asarray(centres)


def skeletonize(mesh: trimesh.Trimesh, cfg: SkeletonConfig, finger_width_m: float, rng: np.random.Generator) -> Skeleton:
    """Skeleton points and grasp centres of ``mesh`` (metres, object frame)."""
    work = resample(mesh, cfg.target_vertices)
    contracted, ratio, used = contract(work, cfg)
    points = farthest_points(contracted, cfg.num_points)
    radius = cfg.cluster_radius_m if cfg.cluster_radius_m > 0 else finger_width_m
    centres = cluster_centres(points, radius, cfg.max_clusters, cfg.n_clusters, rng)
    return Skeleton(points=points, centres=centres, area_ratio=ratio, iterations=used)
