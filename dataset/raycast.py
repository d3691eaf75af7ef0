"""Ray casting boxes and a ground plane in numpy: depth, ids and normals for a pinhole camera.

Used by the synthetic dataset maker. Camera frame OpenCV (x right, y down, z forward);
rays go through pixel centres (u, v) = (col + 0.5, row + 0.5) with direction
K^-1 (u, v, 1), so the ray parameter t of a hit is its z-depth in metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Box:
    """An oriented box: pose T_world_box (4x4, m), half extents (m), the instance id it draws as."""

    T_world_box: np.ndarray
    half: np.ndarray
    instance_id: int


def pixel_rays(K: np.ndarray, width: int, height: int) -> np.ndarray:
    """(H, W, 3) ray directions in the camera frame with z = 1."""
    u = np.arange(width) + 0.5
    v = np.arange(height) + 0.5
    uu, vv = np.meshgrid(u, v)
    Kinv = np.linalg.inv(K)
    pix = np.stack([uu, vv, np.ones_like(uu)], axis=-1)
    return pix @ Kinv.T


def cast(T_world_cam: np.ndarray, K: np.ndarray, width: int, height: int, boxes, plane_half=None, plane_z: float = 0.0):
    """Z-depth (H, W) float32 (0 = no hit), instance ids (H, W) int32 (0 = ground/none), normals (H, W, 3) world.

    ``plane_half`` (hx, hy): a finite ground plane z = ``plane_z`` centred at the world origin,
    drawn with id 0; None for no plane.
    """
    rays_cam = pixel_rays(K, width, height).reshape(-1, 3)
    R, o = T_world_cam[:3, :3], T_world_cam[:3, 3]
    rays_w = rays_cam @ R.T
    n = rays_w.shape[0]
    best_t = np.full(n, np.inf)
    ids = np.zeros(n, dtype=np.int32)
    normals = np.zeros((n, 3))
    if plane_half is not None:
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (plane_z - o[2]) / rays_w[:, 2]
        hit_pts = o + rays_w * t[:, None]
        ok = (t > 0) & (np.abs(hit_pts[:, 0]) <= plane_half[0]) & (np.abs(hit_pts[:, 1]) <= plane_half[1])
        best_t[ok] = t[ok]
        normals[ok] = (0.0, 0.0, 1.0)
    for box in boxes:
        Rb, tb = box.T_world_box[:3, :3], box.T_world_box[:3, 3]
        ob = Rb.T @ (o - tb)
        db = rays_w @ Rb  # = (Rb^T d) row-wise
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (-box.half - ob) / db
            t2 = (box.half - ob) / db
        tlo = np.nan_to_num(np.minimum(t1, t2), nan=-np.inf)
        thi = np.nan_to_num(np.maximum(t1, t2), nan=np.inf)
        tnear = tlo.max(axis=1)
        tfar = thi.min(axis=1)
        hit = (tnear <= tfar) & (tnear > 0) & (tnear < best_t)
        if not hit.any():
            continue
        axis = tlo[hit].argmax(axis=1)
        sign = -np.sign(db[hit, axis])
        local_n = np.zeros((hit.sum(), 3))
        local_n[np.arange(len(axis)), axis] = sign
        best_t[hit] = tnear[hit]
        ids[hit] = box.instance_id
        normals[hit] = local_n @ Rb.T
    depth = np.where(np.isfinite(best_t), best_t, 0.0).astype(np.float32)
    return depth.reshape(height, width), ids.reshape(height, width), normals.reshape(height, width, 3)
