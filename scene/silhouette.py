"""Pixels a body would cover with nothing in front of it, by projecting its triangles (numpy, no bpy).

The same count as casting one ray per pixel centre against the body alone
(``bl_raycast.SceneRays.unoccluded_pixels``, the reference): when the whole mesh is in
front of the camera, a ray through a pixel centre meets it exactly when that centre lies
in the projection of one of its triangles (closed or not: rays hit both sides). Same
pixel grid (the body's projected box, subsampled with the same stride when it is large).
It costs triangles x pixels, rays cost pixels: worth it for meshes with few triangles
(the carrier, boxes). Frames: OpenCV camera (x right, y down, z forward); pixel centres
at (col + 0.5, row + 0.5).
"""

from __future__ import annotations

import numpy as np

MIN_Z_M = 1e-6
MAX_TRIANGLES = 48  # above this, one ray per pixel is cheaper


def unoccluded_pixels(vertices_world, faces, camera, max_rays: int = 40000) -> int | None:
    """Silhouette area in pixels of the mesh seen by ``camera`` (a CameraSpec); None where projection
    cannot stand in for rays (part of the mesh behind the camera or beyond twice the far clip)."""
    intr = camera.intrinsics
    T_cam_world = np.linalg.inv(np.asarray(camera.T_world_cam, dtype=float))
    p = np.asarray(vertices_world, dtype=float) @ T_cam_world[:3, :3].T + T_cam_world[:3, 3]
    if len(p) == 0 or p[:, 2].min() <= MIN_Z_M or np.linalg.norm(p, axis=1).max() >= 2 * camera.clip_end_m:
        return None
    uv = (p @ intr.K.T)[:, :2] / p[:, 2:3]
    u0, v0 = (int(np.clip(np.floor(uv[:, k].min()), 0, lim)) for k, lim in ((0, intr.width), (1, intr.height)))
    u1, v1 = (int(np.clip(np.ceil(uv[:, k].max()), 0, lim)) for k, lim in ((0, intr.width), (1, intr.height)))
    if u1 <= u0 or v1 <= v0:
        return 0
    stride = max(1, int(np.ceil(np.sqrt((u1 - u0) * (v1 - v0) / max_rays))))
    cols, rows = np.arange(u0, u1, stride) + 0.5, np.arange(v0, v1, stride) + 0.5
    covered = np.zeros((len(rows), len(cols)), dtype=bool)
    for a, b, c in uv[np.asarray(faces, dtype=np.int64)].tolist():
        area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        if abs(area) <= 1e-12:  # edge-on: covers no pixel centre
            continue
        c0, c1 = np.searchsorted(cols, min(a[0], b[0], c[0])), np.searchsorted(cols, max(a[0], b[0], c[0]), side="right")
        r0, r1 = np.searchsorted(rows, min(a[1], b[1], c[1])), np.searchsorted(rows, max(a[1], b[1], c[1]), side="right")
        if c1 <= c0 or r1 <= r0:
            continue
        uu, vv = cols[None, c0:c1], rows[r0:r1, None]
        sign = 1.0 if area > 0 else -1.0
        inside = np.ones((r1 - r0, c1 - c0), dtype=bool)
        for p0, p1 in ((a, b), (b, c), (c, a)):
            inside &= ((p1[0] - p0[0]) * (vv - p0[1]) - (p1[1] - p0[1]) * (uu - p0[0])) * sign >= 0.0
        covered[r0:r1, c0:c1] |= inside
    return int(round(int(covered.sum()) * stride * stride))
