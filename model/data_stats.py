"""What training measures of its scenes and keeps in model.json: the jaw ratio and the pixel density (numpy only)."""

from __future__ import annotations

import numpy as np

from .depth_io import working_distance


def jaw_ratio(scenes) -> float:
    """Median jaw/width of the scenes' rectangles (0.5 without any): the jaw size predictions are drawn with."""
    ratios = [r for s in scenes for r in (s.rects[:, 4] / np.maximum(s.rects[:, 3], 1e-6)).tolist()]
    return float(np.clip(np.median(ratios), 0.05, 2.0)) if ratios else 0.5


def pixel_density(scenes) -> dict | None:
    """The scenes' mean focal length (px), working distance (median valid depth, m) and pixels per metre there,
    so predict can bring another camera's image to the same pixel density; None when no scene has depth."""
    f, z, ppm = [], [], []
    for scene in scenes:
        fs = float(np.sqrt(scene.K[0, 0] * scene.K[1, 1]))
        zs = working_distance(scene.depth)
        if zs > 0:
            f.append(fs)
            z.append(zs)
            ppm.append(fs / zs)
    if not ppm:
        return None
    return {
        "focal_px": float(np.mean(f)),
        "working_distance_m": float(np.mean(z)),
        "px_per_m": float(np.mean(ppm)),
        "scenes": len(ppm),
        "definition": "focal length / median valid depth of each training image, averaged",
    }
