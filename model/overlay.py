"""Pictures: grasp rectangles drawn over a colour-mapped depth image (numpy + OpenCV).

Colours (BGR): ground truth blue, a matching prediction green, a failing one red; the
jaw sides of a rectangle are drawn thick (where the fingers go), the others thin.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..common.png import write_png
from ..common.rects import as_rects, corners

GT_COLOUR = (255, 160, 0)
MATCH_COLOUR = (0, 200, 0)
MISS_COLOUR = (0, 0, 255)


def depth_colour(depth: np.ndarray) -> np.ndarray:
    """An 8-bit BGR picture of depth (near bright); holes black."""
    import cv2

    d = np.asarray(depth, np.float32)
    valid = d > 0
    img = np.zeros(d.shape, np.uint8)
    if valid.any():
        lo, hi = float(d[valid].min()), float(d[valid].max())
        img[valid] = np.clip(255 * (hi - d[valid]) / max(hi - lo, 1e-6), 0, 255).astype(np.uint8)
    out = cv2.applyColorMap(img, cv2.COLORMAP_BONE)
    out[~valid] = 0
    return out


def draw_rects(image: np.ndarray, rects, colour, thickness: int = 1, labels=None) -> np.ndarray:
    """Draw (N, 5) rectangles on a BGR image in place (OpenCV pixel centres are at integers)."""
    import cv2

    if rects is None or len(rects) == 0:
        return image
    for i, r in enumerate(as_rects(rects)):
        pts = corners(r) - 0.5
        p = np.round(pts * 16).astype(np.int32)  # 4 fractional bits
        for a, b, thick in ((0, 1, 1), (1, 2, 2), (2, 3, 1), (3, 0, 2)):
            cv2.line(image, tuple(p[a]), tuple(p[b]), colour, thickness * thick, cv2.LINE_AA, shift=4)
        if labels is not None:
            cv2.putText(image, str(labels[i]), (int(r[0]) + 3, int(r[1]) - 3), cv2.FONT_HERSHEY_SIMPLEX, 0.35, colour, 1, cv2.LINE_AA)
    return image


def grasp_overlay(depth: np.ndarray, predicted=None, matched=None, ground_truth=None, quality_map: np.ndarray | None = None) -> np.ndarray:
    """BGR picture: depth, optional quality heat map blended in, ground truth and ranked predictions."""
    import cv2

    img = depth_colour(depth)
    if quality_map is not None:
        q = np.clip(np.asarray(quality_map, np.float32), 0, 1)
        heat = cv2.applyColorMap((q * 255).astype(np.uint8), cv2.COLORMAP_JET)
        alpha = (0.5 * q)[..., None]
        img = (img * (1 - alpha) + heat * alpha).astype(np.uint8)
    if ground_truth is not None and len(ground_truth):
        draw_rects(img, ground_truth, GT_COLOUR)
    if predicted is not None and len(predicted):
        pred = as_rects(predicted)
        for rank in range(len(pred) - 1, -1, -1):  # best drawn last, on top
            ok = matched is None or bool(matched[rank])
            draw_rects(img, pred[rank : rank + 1], MATCH_COLOUR if ok else MISS_COLOUR, 2 if rank == 0 else 1, labels=[rank + 1])
    return img


def write_overlay(path: str | Path, image: np.ndarray) -> Path:
    """Write a BGR picture from :func:`grasp_overlay` as PNG, atomically."""
    return write_png(path, image, channel_order="bgr")
