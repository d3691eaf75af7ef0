"""Baseline planners: (depth in metres, intrinsics K, rng, workspace mask) to ranked PixelGrasps.

Depth is the z-depth of the OpenCV camera frame, 0 or NaN where nothing was seen. The
workspace mask (None: the whole image) marks the pixels over the carrier's inside.
The foreground is everything in the workspace clearly above the carrier floor: pixels
nearer to the camera than the floor depth (the far end of the workspace's depth
histogram) by ``margin_m``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.rects import wrap_half_pi
from .grasps import PixelGrasp


def foreground_mask(depth: np.ndarray, margin_m: float = 0.01, workspace: np.ndarray | None = None) -> np.ndarray:
    """Workspace pixels at least ``margin_m`` nearer than the floor (the 95th depth percentile)."""
    valid = np.isfinite(depth) & (depth > 0)
    if workspace is not None:
        valid &= workspace
    if not valid.any():
        return valid
    floor = np.percentile(depth[valid], 95)
    return valid & (depth < floor - margin_m)


def default_width_px(depth_m: float, K: np.ndarray, width_m: float) -> float:
    """Pixel width of ``width_m`` at ``depth_m``."""
    return float(width_m * np.asarray(K)[0, 0] / max(depth_m, 1e-6))


@dataclass(frozen=True)
class RandomForegroundPlanner:
    """Picks foreground pixels at random, with a random jaw angle and a fixed opening."""

    width_m: float = 0.07
    proposals: int = 20
    margin_m: float = 0.01

    name = "random"

    def __call__(self, depth, K, rng: np.random.Generator, workspace=None) -> list:
        mask = foreground_mask(depth, self.margin_m, workspace)
        rows, cols = np.nonzero(mask)
        if rows.size == 0:
            return []
        picks = rng.choice(rows.size, size=min(self.proposals, rows.size), replace=False)
        return [
            PixelGrasp(
                float(cols[i]) + 0.5,
                float(rows[i]) + 0.5,
                float(rng.uniform(-np.pi / 2, np.pi / 2)),
                default_width_px(depth[rows[i], cols[i]], K, self.width_m),
                1.0 / (1 + k),
            )
            for k, i in enumerate(picks)
        ]


@dataclass(frozen=True)
class HighestPointPlanner:
    """Grasps the highest surfaces (nearest to the camera) at their centres, closing across their short axes.

    A surface is the connected region of foreground pixels within ``tolerance_m`` of the
    nearest remaining depth; its principal axes set the jaw angle. Up to ``proposals``
    surfaces, highest first, each removed before the next is looked for.
    """

    width_m: float = 0.07
    tolerance_m: float = 0.01
    margin_m: float = 0.01
    proposals: int = 5

    name = "highest"

    def __call__(self, depth, K, rng: np.random.Generator, workspace=None) -> list:
        from scipy import ndimage

        mask = foreground_mask(depth, self.margin_m, workspace)
        out = []
        while mask.any() and len(out) < self.proposals:
            masked = np.where(mask, depth, np.inf)
            row, col = np.unravel_index(np.argmin(masked), depth.shape)
            top = mask & (depth < depth[row, col] + self.tolerance_m)
            labels, _ = ndimage.label(top)
            region = labels == labels[row, col]
            mask &= ~ndimage.binary_dilation(region, iterations=2)
            rr, cc = np.nonzero(region)
            if rr.size < 3:
                continue  # a speck (edge pixel), not a surface
            out.append(_surface_grasp(depth, K, rr, cc, self.width_m, 1.0 / (1 + len(out))))
        return out


def _surface_grasp(depth, K, rr, cc, width_m, quality) -> PixelGrasp:
    """The grasp at the centre of one surface region (pixel rows ``rr``, cols ``cc``) across its minor axis."""
    pts = np.column_stack([cc, rr]).astype(float)
    centre = pts.mean(axis=0)
    nearest = np.argmin(((pts - centre) ** 2).sum(axis=1))  # stay on the surface for concave regions
    u, v = pts[nearest] + 0.5
    eigvals, eigvecs = np.linalg.eigh(np.cov((pts - centre).T))
    minor = eigvecs[:, 0]
    angle = wrap_half_pi(np.arctan2(minor[1], minor[0]))
    z = float(depth[int(v), int(u)])
    return PixelGrasp(float(u), float(v), angle, default_width_px(z, K, width_m), quality)
