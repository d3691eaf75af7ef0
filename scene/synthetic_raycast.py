"""Ray casting boxes, cylinders and a ground plane in numpy: depth, ids and normals for a pinhole camera.

Used by the synthetic dataset maker (scene/synthetic.py). Camera frame OpenCV (x right,
y down, z forward); rays go through pixel centres (u, v) = (col + 0.5, row + 0.5) with
direction K^-1 (u, v, 1), so the ray parameter t of a hit is its z-depth in metres.
Each shape is hit in its own frame (a rigid motion keeps t), nearest hit wins.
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

    @property
    def T_world(self) -> np.ndarray:
        return self.T_world_box

    @property
    def bound(self) -> float:
        """Radius of the sphere about the centre that holds the shape."""
        return float(np.linalg.norm(self.half))

    def hit(self, o: np.ndarray, d: np.ndarray):
        """(t, local normals) of rays o + t d (o (3,), d (N, 3), shape frame); t = inf without a hit."""
        h = np.asarray(self.half, float)
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (-h - o) / d, (h - o) / d
        tlo = np.nan_to_num(np.minimum(t1, t2), nan=-np.inf)
        thi = np.nan_to_num(np.maximum(t1, t2), nan=np.inf)
        tnear, tfar = tlo.max(axis=1), thi.min(axis=1)
        t = np.where((tnear <= tfar) & (tnear > 0), tnear, np.inf)
        axis = tlo.argmax(axis=1)
        n = np.zeros_like(d)
        rows = np.arange(len(d))
        n[rows, axis] = -np.sign(d[rows, axis])
        return t, n


@dataclass(frozen=True)
class Cylinder:
    """A closed cylinder along its local z: pose T_world_cyl, radius and half length (m), instance id."""

    T_world_cyl: np.ndarray
    radius: float
    half_length: float
    instance_id: int

    @property
    def T_world(self) -> np.ndarray:
        return self.T_world_cyl

    @property
    def bound(self) -> float:
        return float(np.hypot(self.radius, self.half_length))

    def hit(self, o: np.ndarray, d: np.ndarray):
        r, hh = float(self.radius), float(self.half_length)
        a = d[:, 0] ** 2 + d[:, 1] ** 2
        b = 2 * (o[0] * d[:, 0] + o[1] * d[:, 1])
        c = o[0] ** 2 + o[1] ** 2 - r * r
        disc = b * b - 4 * a * c
        with np.errstate(divide="ignore", invalid="ignore"):
            t_side = (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a)
            z_side = o[2] + t_side * d[:, 2]
            best = np.where((disc >= 0) & (a > 0) & (t_side > 0) & (np.abs(z_side) <= hh), t_side, np.inf)
            side = np.isfinite(best)
            cap_sign = np.zeros(len(d))
            for cap in (-hh, hh):
                t_cap = (cap - o[2]) / d[:, 2]
                x, y = o[0] + t_cap * d[:, 0], o[1] + t_cap * d[:, 1]
                ok = (t_cap > 0) & (x * x + y * y <= r * r) & (t_cap < best)
                best = np.where(ok, t_cap, best)
                side &= ~ok
                cap_sign = np.where(ok, np.sign(cap), cap_sign)
        n = np.zeros_like(d)
        p = o + np.where(np.isfinite(best), best, 0.0)[:, None] * d
        n[side, :2] = p[side, :2] / r
        n[~side, 2] = cap_sign[~side]
        return best, n


def pixel_rays(K: np.ndarray, width: int, height: int) -> np.ndarray:
    """(H, W, 3) ray directions in the camera frame with z = 1."""
    u = np.arange(width) + 0.5
    v = np.arange(height) + 0.5
    uu, vv = np.meshgrid(u, v)
    pix = np.stack([uu, vv, np.ones_like(uu)], axis=-1)
    return pix @ np.linalg.inv(K).T


def cast(T_world_cam: np.ndarray, K: np.ndarray, width: int, height: int, shapes, plane_half=None, plane_z: float = 0.0):
    """Z-depth (H, W) float32 (0 = no hit), instance ids (H, W) int32 (0 = ground/none), normals (H, W, 3) world.

    ``shapes``: Box and Cylinder. ``plane_half`` (hx, hy): a finite ground plane z = ``plane_z``
    centred at the world origin, drawn with id 0; None for no plane.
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
    d2 = np.einsum("ij,ij->i", rays_w, rays_w)
    for shape in shapes:
        Rs, ts = shape.T_world[:3, :3], shape.T_world[:3, 3]
        c = ts - o  # only rays passing within the shape's bounding sphere are tested (the same hits, far fewer)
        miss2 = c @ c - (rays_w @ c) ** 2 / d2
        near = np.flatnonzero(miss2 <= (shape.bound * (1 + 1e-9) + 1e-12) ** 2)
        if not len(near):
            continue
        t, local_n = shape.hit(Rs.T @ (o - ts), rays_w[near] @ Rs)  # rays_w @ Rs = (Rs^T d) row-wise
        hit = t < best_t[near]
        if not hit.any():
            continue
        rows = near[hit]
        best_t[rows] = t[hit]
        ids[rows] = shape.instance_id
        normals[rows] = local_n[hit] @ Rs.T
    depth = np.where(np.isfinite(best_t), best_t, 0.0).astype(np.float32)
    return depth.reshape(height, width), ids.reshape(height, width), normals.reshape(height, width, 3)
