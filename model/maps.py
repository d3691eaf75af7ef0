"""GG-CNN training maps rasterised from grasp rectangles (numpy only).

Each rectangle paints its centre third (a third of the opening along the closing axis,
the full jaw size across it) into four maps of the image's shape: grasp quality,
cos(2 angle), sin(2 angle) and the opening width in pixels (Morrison et al. 2018,
Sec. IV-B). A pixel belongs to a rectangle when its centre lies inside; the pixel
holding the rectangle's centre is always painted so small grasps do not vanish.
Where rectangles overlap the one with the higher quality wins.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.rects import ANGLE, CU, CV, JAW, WIDTH, as_rects

CENTRE_FRACTION = 1.0 / 3.0
# the pixels a positive paints: its rectangle's centre third whatever lies there, or only its own instance's there
LABEL_PIXELS = ("rectangle", "grasped_object")


@dataclass
class GraspMaps:
    """The four target maps (H, W) float32: quality, cos 2a, sin 2a, width (pixels)."""

    quality: np.ndarray
    cos: np.ndarray
    sin: np.ndarray
    width: np.ndarray

    def stack(self, width_scale: float) -> np.ndarray:
        """(4, H, W) float32 with the width divided by ``width_scale`` (pixels) as the network sees it."""
        return np.stack([self.quality, self.cos, self.sin, self.width / width_scale]).astype(np.float32)


def rasterise(rects, shape: tuple[int, int], quality=None, fraction: float = CENTRE_FRACTION, owners=None) -> GraspMaps:
    """Maps of size ``shape`` (H, W) from (N, 5) rectangles and per-rectangle ``quality`` (default 1).

    ``owners``: None (a rectangle paints its whole centre third) or ``(instance_map, instance_ids)``, the instance
    id under each pixel (H, W) and each rectangle's (N,): a rectangle paints only its own instance's pixels (and its
    centre pixel)."""
    h, w = shape
    q_map = np.zeros((h, w), np.float32)
    cos_map = np.zeros((h, w), np.float32)
    sin_map = np.zeros((h, w), np.float32)
    width_map = np.zeros((h, w), np.float32)
    if rects is None or len(rects) == 0:
        return GraspMaps(q_map, cos_map, sin_map, width_map)
    r = as_rects(rects)
    q = np.ones(len(r)) if quality is None else np.asarray(quality, dtype=float)
    if q.shape != (len(r),):
        raise ValueError(f"quality must have one value per rectangle ({len(r)}), got shape {q.shape}")
    if owners is not None:
        instance_map, ids = np.asarray(owners[0]), np.asarray(owners[1])
        if instance_map.shape != (h, w) or ids.shape != (len(r),):
            raise ValueError(
                f"owners must be an ({h}, {w}) instance map and one instance id per rectangle ({len(r)}), got {instance_map.shape} and {ids.shape}"
            )
    painted = np.full((h, w), -1.0)
    for i in np.argsort(q, kind="stable"):  # ascending: the best grasp is painted last
        own = None if owners is None else (instance_map, ids[i])
        _paint(r[i], q[i], fraction, painted, q_map, cos_map, sin_map, width_map, own)
    return GraspMaps(q_map, cos_map, sin_map, width_map)


def footprint(rect, shape: tuple[int, int], fraction: float = CENTRE_FRACTION, own=None):
    """The pixels one rectangle (5,) paints into maps of ``shape`` (H, W): ``(region, inside)``, ``region`` the
    (rows, cols) slices of its bounding box in the image and ``inside`` (bool, the region's shape) the painted
    pixels; None where the box lies outside the image. ``own``: None, or ``(instance_map, instance_id)`` to keep
    only the pixels of that instance (the centre pixel stays)."""
    h, w = shape
    cu, cv, angle, width, jaw = rect[CU], rect[CV], rect[ANGLE], rect[WIDTH], rect[JAW]
    half_len, half_jaw = 0.5 * fraction * width, 0.5 * jaw
    reach = np.hypot(half_len, half_jaw) + 1.0
    u0, u1 = int(max(np.floor(cu - reach), 0)), int(min(np.ceil(cu + reach), w))
    v0, v1 = int(max(np.floor(cv - reach), 0)), int(min(np.ceil(cv + reach), h))
    if u0 >= u1 or v0 >= v1:
        return None
    uu, vv = np.meshgrid(np.arange(u0, u1) + 0.5 - cu, np.arange(v0, v1) + 0.5 - cv)
    c, s = np.cos(angle), np.sin(angle)
    along = uu * c + vv * s
    across = -uu * s + vv * c
    inside = (np.abs(along) <= half_len + 1e-9) & (np.abs(across) <= half_jaw + 1e-9)
    if own is not None:
        inside &= own[0][v0:v1, u0:u1] == own[1]
    iu, iv = int(np.floor(cu)), int(np.floor(cv))
    if u0 <= iu < u1 and v0 <= iv < v1:
        inside[iv - v0, iu - u0] = True
    return (slice(v0, v1), slice(u0, u1)), inside


def _paint(rect, q, fraction, painted, q_map, cos_map, sin_map, width_map, own=None):
    found = footprint(rect, q_map.shape, fraction, own)
    if found is None:
        return
    region, inside = found
    angle, width = rect[ANGLE], rect[WIDTH]
    take = inside & (q >= painted[region])
    painted[region][take] = q
    q_map[region][take] = q
    cos_map[region][take] = np.cos(2 * angle)
    sin_map[region][take] = np.sin(2 * angle)
    width_map[region][take] = width
