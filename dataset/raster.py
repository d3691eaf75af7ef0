"""Silhouettes of triangle meshes in a pinhole camera (numpy, no OpenGL).

Pixel convention of the annotation schema: the centre of pixel (col, row) is at
(u, v) = (col + 0.5, row + 0.5). The canvas extends ``margin`` image sizes beyond every
border so truncated parts of an object are counted too (as the BOP toolkit does with
its 3x canvas).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NEAR_M = 1e-3


@dataclass(frozen=True)
class Silhouette:
    """A mask on the enlarged canvas; ``offset`` (ox, oy) is where image pixel (0, 0) lies on it."""

    canvas: np.ndarray  # (H * (1 + 2 margin), W * (1 + 2 margin)) bool
    offset: tuple
    width: int
    height: int

    def in_image(self) -> np.ndarray:
        ox, oy = self.offset
        return self.canvas[oy : oy + self.height, ox : ox + self.width]

    def image_coords(self):
        """(xs, ys) of every canvas pixel in image index coordinates (may be negative)."""
        ys, xs = np.nonzero(self.canvas)
        return xs - self.offset[0], ys - self.offset[1]


def silhouette(
    vertices_obj: np.ndarray, faces: np.ndarray, T_cam_obj: np.ndarray, K: np.ndarray, width: int, height: int, margin: int = 1
) -> Silhouette:
    """Silhouette of a mesh (vertices in the object frame, metres) posed by ``T_cam_obj``.

    A pixel is inside when its centre lies in a projected triangle (the rule a ray cast
    through pixel centres follows). Triangles with a vertex closer than 1 mm to the
    camera plane are left out.
    """
    R, t = np.asarray(T_cam_obj)[:3, :3], np.asarray(T_cam_obj)[:3, 3]
    cam = vertices_obj @ R.T + t
    z = cam[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = (cam @ np.asarray(K).T)[:, :2] / z[:, None]
    ox, oy = margin * width, margin * height
    H, W = height * (1 + 2 * margin), width * (1 + 2 * margin)
    canvas = np.zeros((H, W), bool)
    tri = (uv + np.array([ox, oy]))[faces[(z > NEAR_M)[faces].all(axis=1)]]  # (N, 3, 2) canvas coordinates
    tri = tri[np.isfinite(tri).all(axis=(1, 2))]
    area = (tri[:, 1, 0] - tri[:, 0, 0]) * (tri[:, 2, 1] - tri[:, 0, 1]) - (tri[:, 1, 1] - tri[:, 0, 1]) * (tri[:, 2, 0] - tri[:, 0, 0])
    tri = tri[np.abs(area) > 1e-12]
    lo = np.clip(np.floor(tri.min(axis=1) - 0.5).astype(np.int64) + 1, 0, [W, H])
    hi = np.clip(np.ceil(tri.max(axis=1) - 0.5).astype(np.int64) + 1, 0, [W, H])  # exclusive
    size = hi - lo
    keep = (size > 0).all(axis=1)
    tri, lo, size = tri[keep], lo[keep], size[keep]
    small = (size <= TILE).all(axis=1)
    _fill_small(canvas, tri[small], lo[small])
    for k in np.nonzero(~small)[0]:
        xs = np.arange(lo[k, 0], lo[k, 0] + size[k, 0])
        ys = np.arange(lo[k, 1], lo[k, 1] + size[k, 1])
        px, py = np.meshgrid(xs + 0.5, ys + 0.5)
        inside = _inside(tri[k][None], px.reshape(1, -1), py.reshape(1, -1))[0].reshape(px.shape)
        canvas[ys[0] : ys[-1] + 1, xs[0] : xs[-1] + 1] |= inside
    return Silhouette(canvas, (ox, oy), width, height)


TILE = 8
CHUNK = 20000


def _inside(tri: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """(N, P) whether points (px, py) (N, P) lie in triangles (N, 3, 2), either winding, edges included."""
    signs = []
    for a, b in ((0, 1), (1, 2), (2, 0)):
        ax, ay = tri[:, a, 0:1], tri[:, a, 1:2]
        bx, by = tri[:, b, 0:1], tri[:, b, 1:2]
        signs.append((bx - ax) * (py - ay) - (by - ay) * (px - ax))
    e = np.stack(signs)
    return (e >= 0).all(axis=0) | (e <= 0).all(axis=0)


def _fill_small(canvas: np.ndarray, tri: np.ndarray, lo: np.ndarray) -> None:
    """Triangles whose pixel bounding box fits a TILE x TILE tile, many at once."""
    H, W = canvas.shape
    grid_y, grid_x = np.mgrid[0:TILE, 0:TILE]
    gx, gy = grid_x.reshape(1, -1), grid_y.reshape(1, -1)
    for start in range(0, len(tri), CHUNK):
        t, low = tri[start : start + CHUNK], lo[start : start + CHUNK]
        ix = low[:, 0:1] + gx
        iy = low[:, 1:2] + gy
        inside = _inside(t, ix + 0.5, iy + 0.5) & (ix < W) & (iy < H)
        canvas[iy[inside], ix[inside]] = True


def bop_bbox(xs: np.ndarray, ys: np.ndarray) -> list[int]:
    """BOP's calc_2d_bbox: [x_min, y_min, x_max - x_min, y_max - y_min] (no +1), [-1]*4 when empty."""
    if len(xs) == 0:
        return [-1, -1, -1, -1]
    return [int(xs.min()), int(ys.min()), int(xs.max() - xs.min()), int(ys.max() - ys.min())]
