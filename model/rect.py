"""Oriented 2D grasp rectangles in pixels (numpy only).

A rectangle is ``(cu, cv, angle, width, jaw)``: centre (u, v) in pixels with the
centre of pixel (0, 0) at (0.5, 0.5); ``angle`` (rad) the direction of the closing
axis from +u towards +v, wrapped to (-pi/2, pi/2]; ``width`` the opening along the
closing axis and ``jaw`` the finger size across it, both in pixels. This is the
``rect`` of schemas/scene_annotation.schema.json as an (N, 5) float array.
"""

from __future__ import annotations

import numpy as np

CU, CV, ANGLE, WIDTH, JAW = range(5)


def wrap_angle(angle) -> np.ndarray:
    """Angles (rad) of an undirected axis wrapped to (-pi/2, pi/2]."""
    a = np.mod(np.asarray(angle, dtype=float) + np.pi / 2, np.pi) - np.pi / 2
    return np.where(a <= -np.pi / 2 + 1e-12, a + np.pi, a)


def angle_difference(a, b) -> np.ndarray:
    """Smallest difference (rad, in [0, pi/2]) between two undirected axes."""
    d = np.mod(np.asarray(a, dtype=float) - np.asarray(b, dtype=float), np.pi)
    return np.minimum(d, np.pi - d)


def as_rects(rects) -> np.ndarray:
    """``rects`` as a float (N, 5) array (a single rectangle becomes (1, 5))."""
    r = np.asarray(rects, dtype=float)
    if r.ndim == 1:
        r = r[None, :]
    if r.ndim != 2 or r.shape[1] != 5:
        raise ValueError(f"grasp rectangles must be (N, 5) [cu, cv, angle, width, jaw], got shape {r.shape}")
    return r


def from_annotation(rect: dict) -> np.ndarray:
    """The (5,) array of an annotation's ``rect`` object."""
    cu, cv = rect["center_px"]
    return np.array([cu, cv, rect["angle_rad"], rect["width_px"], rect["jaw_px"]], dtype=float)


def to_annotation(row) -> dict:
    """An annotation ``rect`` object from a (5,) array."""
    cu, cv, angle, width, jaw = (float(x) for x in row)
    return {"center_px": [cu, cv], "angle_rad": float(wrap_angle(angle)), "width_px": width, "jaw_px": jaw}


def corners(rect) -> np.ndarray:
    """The four corners (4, 2) in (u, v) pixels, counter-clockwise in the math sense of (u, v)."""
    cu, cv, angle, width, jaw = np.asarray(rect, dtype=float)[:5]
    a = np.array([np.cos(angle), np.sin(angle)]) * width / 2
    n = np.array([-np.sin(angle), np.cos(angle)]) * jaw / 2
    c = np.array([cu, cv])
    return np.array([c - a - n, c + a - n, c + a + n, c - a + n])


def polygon_area(poly: np.ndarray) -> float:
    """Signed-free area of a simple polygon (M, 2) (shoelace)."""
    if len(poly) < 3:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _clip(subject: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sutherland-Hodgman: the part of convex ``subject`` left of edge a->b."""
    if len(subject) == 0:
        return subject
    edge = b - a
    side = edge[0] * (subject[:, 1] - a[1]) - edge[1] * (subject[:, 0] - a[0])
    out = []
    n = len(subject)
    for i in range(n):
        p, q = subject[i], subject[(i + 1) % n]
        sp, sq = side[i], side[(i + 1) % n]
        if sp >= 0:
            out.append(p)
        if (sp >= 0) != (sq >= 0):
            t = sp / (sp - sq)
            out.append(p + t * (q - p))
    return np.array(out) if out else np.zeros((0, 2))


def intersection_area(rect_a, rect_b) -> float:
    """Exact area (px^2) of the intersection of two oriented rectangles."""
    pa, pb = corners(rect_a), corners(rect_b)
    if _signed_area(pa) < 0:
        pa = pa[::-1]
    if _signed_area(pb) < 0:
        pb = pb[::-1]
    poly = pa
    for i in range(4):
        poly = _clip(poly, pb[i], pb[(i + 1) % 4])
        if len(poly) == 0:
            return 0.0
    return polygon_area(poly)


def _signed_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def iou(rect_a, rect_b) -> float:
    """Intersection over union of two oriented rectangles (0 when either has no area)."""
    area_a = float(rect_a[WIDTH] * rect_a[JAW])
    area_b = float(rect_b[WIDTH] * rect_b[JAW])
    if area_a <= 0 or area_b <= 0:
        return 0.0
    # quick reject: centres farther apart than the half diagonals
    reach = 0.5 * (np.hypot(rect_a[WIDTH], rect_a[JAW]) + np.hypot(rect_b[WIDTH], rect_b[JAW]))
    if np.hypot(rect_a[CU] - rect_b[CU], rect_a[CV] - rect_b[CV]) >= reach:
        return 0.0
    inter = intersection_area(rect_a, rect_b)
    return inter / (area_a + area_b - inter)
