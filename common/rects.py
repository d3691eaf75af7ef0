"""2D grasp rectangles: projection of 6D grasps, angle wrapping, corners, IoU, Jacquard and Cornell text.

The one home of bingrasp's rectangle (schemas/scene_annotation.schema.json, ``grasps[].rect``):
``center_px`` (u, v) is where the grasp origin projects, with the centre of pixel (0, 0) at
(0.5, 0.5); ``angle_rad`` is the direction of the closing axis (finger to finger) in the image,
from +u towards +v (clockwise on screen, since v points down), wrapped to (-pi/2, pi/2];
``width_px`` is the opening along the closing axis and ``jaw_px`` the finger size across it.
As an array a rectangle is ``(cu, cv, angle, width, jaw)``; many are an (N, 5) float array.

Both grasp text formats use pixel *index* coordinates (x = column, y = row, the centre of
pixel (0, 0) at (0, 0)), so every export subtracts 0.5 from u and v and every import adds it.

**Jacquard** (``*_grasps.txt``): one grasp per line, ``x;y;theta;opening;jaw``, theta in
degrees with the sign of ``angle_rad`` (from +x towards +y, clockwise on screen). Readers such
as GG-CNN and GR-ConvNet negate it (``Grasp(center=(y, x), angle=-theta)``); a grasp they write
back with ``to_jacquard`` has the same theta again.

**Cornell** (``pcd####cpos.txt`` / ``cneg.txt``): four lines ``x y`` per rectangle, the corners
in this order, with d = (cos a, sin a) the closing axis and n = (-sin a, cos a) the jaw axis::

    p0 = c - w/2 d - j/2 n      p0 -> p1 runs along the closing axis (length = opening w)
    p1 = c + w/2 d - j/2 n      p1 -> p2 is a finger's edge           (length = jaw j)
    p2 = c + w/2 d + j/2 n
    p3 = c - w/2 d + j/2 n

the order GG-CNN's ``load_from_cornell_file`` reads and its ``Grasp.as_gr`` writes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import frames
from .camera import image_direction

CU, CV, ANGLE, WIDTH, JAW = range(5)
PIXEL_CENTRE_OFFSET = 0.5
"""bingrasp pixel (u, v) minus this = the index coordinates of Jacquard and Cornell."""


def wrap_half_pi(angle):
    """Angles (rad) of an undirected axis wrapped to (-pi/2, pi/2]; a float for a float, else an array."""
    a = np.mod(np.asarray(angle, dtype=float) + np.pi / 2, np.pi) - np.pi / 2  # [-pi/2, pi/2)
    a = np.where(a <= -np.pi / 2 + 1e-12, a + np.pi, a)
    return float(a) if a.ndim == 0 else a


def angle_difference(a, b) -> np.ndarray:
    """Smallest difference (rad, in [0, pi/2]) between two undirected axes."""
    d = np.mod(np.asarray(a, dtype=float) - np.asarray(b, dtype=float), np.pi)
    return np.minimum(d, np.pi - d)


def project_grasps(K, T_cam_grasp, width_m, jaw_m) -> dict:
    """Image rectangles of 6D grasps: arrays ``center_px`` (N, 2), ``angle_rad``, ``width_px``, ``jaw_px`` (N,).

    ``T_cam_grasp`` (N, 4, 4) or (4, 4) in the OpenCV camera frame (metres); grasp frame +y is
    the closing axis. The opening is the chord between the projected finger points (origin
    +- width/2 along +y), so it is exactly the distance between where the two pads appear in
    the image, for any grasp pose and pixel aspect; ``angle_rad`` is that chord's direction.
    ``jaw_px`` is ``jaw_m`` across the chord at the origin's depth (pixel aspect respected).
    """
    T = np.asarray(T_cam_grasp, dtype=float).reshape(-1, 4, 4)
    K = np.asarray(K, dtype=float)
    width = np.broadcast_to(np.asarray(width_m, dtype=float), (len(T),))
    if len(T) == 0:
        empty = np.zeros(0)
        return {"center_px": np.zeros((0, 2)), "angle_rad": empty, "width_px": empty, "jaw_px": empty}
    origin = T[:, :3, 3]
    half = T[:, :3, 1] * (width[:, None] / 2.0)
    near = origin.copy()
    near[:, 2] = np.maximum(near[:, 2], 1e-9)
    centre = frames.project_points(K, near)
    ends = [frames.project_points(K, _in_front(origin + s * half)) for s in (-1.0, 1.0)]
    chord = ends[1] - ends[0]
    angle = np.arctan2(chord[:, 1], chord[:, 0])
    across = angle + np.pi / 2
    span = np.array([image_direction(a, K)[1] for a in across])  # metres per pixel per metre of depth
    return {
        "center_px": centre,
        "angle_rad": wrap_half_pi(angle),
        "width_px": np.hypot(chord[:, 0], chord[:, 1]),
        "jaw_px": float(jaw_m) / (near[:, 2] * span),
    }


def _in_front(points: np.ndarray) -> np.ndarray:
    p = np.array(points, dtype=float)
    p[:, 2] = np.maximum(p[:, 2], 1e-9)
    return p


def project_grasp(K, T_cam_grasp, width_m: float, jaw_m: float) -> dict:
    """The annotation ``rect`` object of one grasp (see :func:`project_grasps`)."""
    r = project_grasps(K, T_cam_grasp, [width_m], jaw_m)
    return {
        "center_px": [float(x) for x in r["center_px"][0]],
        "angle_rad": float(r["angle_rad"][0]),
        "width_px": float(r["width_px"][0]),
        "jaw_px": float(r["jaw_px"][0]),
    }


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
    return {"center_px": [cu, cv], "angle_rad": wrap_half_pi(angle), "width_px": width, "jaw_px": jaw}


def corners(rect) -> np.ndarray:
    """The four corners (4, 2) in (u, v) pixels of a (5,) rectangle, in the Cornell order above; (N, 4, 2) of (N, 5)."""
    r = np.asarray(rect, dtype=float)
    cu, cv, angle, width, jaw = (r[..., i] for i in range(5))
    d = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    n = np.stack([-d[..., 1], d[..., 0]], axis=-1)
    c = np.stack([cu, cv], axis=-1)
    hw, hj = (width / 2)[..., None], (jaw / 2)[..., None]
    return np.stack([c - hw * d - hj * n, c + hw * d - hj * n, c + hw * d + hj * n, c - hw * d + hj * n], axis=-2)


def from_corners(points) -> np.ndarray:
    """The (5,) rectangle of four corners (u, v) in the Cornell order."""
    p = np.asarray(points, dtype=float).reshape(4, 2)
    c = p.mean(axis=0)
    along, jaw = p[1] - p[0], p[2] - p[1]
    return np.array([c[0], c[1], wrap_half_pi(math.atan2(along[1], along[0])), np.hypot(*along), np.hypot(*jaw)])


def polygon_area(poly: np.ndarray) -> float:
    """Unsigned area of a simple polygon (M, 2) (shoelace)."""
    return abs(_signed_area(poly)) if len(poly) >= 3 else 0.0


def _signed_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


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


def iou(rect_a, rect_b) -> float:
    """Intersection over union of two oriented rectangles (0 when either has no area)."""
    area_a = float(rect_a[WIDTH] * rect_a[JAW])
    area_b = float(rect_b[WIDTH] * rect_b[JAW])
    if area_a <= 0 or area_b <= 0:
        return 0.0
    reach = 0.5 * (np.hypot(rect_a[WIDTH], rect_a[JAW]) + np.hypot(rect_b[WIDTH], rect_b[JAW]))
    if np.hypot(rect_a[CU] - rect_b[CU], rect_a[CV] - rect_b[CV]) >= reach:
        return 0.0
    inter = intersection_area(rect_a, rect_b)
    return inter / (area_a + area_b - inter)


@dataclass(frozen=True)
class Rect:
    """One grasp rectangle in bingrasp's convention (pixels, radians), for the text formats."""

    u: float
    v: float
    angle_rad: float
    width_px: float
    jaw_px: float

    @classmethod
    def from_annotation(cls, rect: dict) -> Rect:
        return cls(*(float(x) for x in from_annotation(rect)))

    @classmethod
    def from_corners(cls, points) -> Rect:
        """The rectangle of four corners (u, v) in the Cornell order."""
        return cls(*(float(x) for x in from_corners(points)))

    def as_array(self) -> np.ndarray:
        return np.array([self.u, self.v, self.angle_rad, self.width_px, self.jaw_px])

    def corners(self) -> np.ndarray:
        """(4, 2) corners (u, v) in the Cornell order, bingrasp pixel coordinates."""
        return corners(self.as_array())

    def close_to(self, other: Rect, tol_px: float = 1e-3, tol_rad: float = 1e-4) -> bool:
        """Same rectangle within tolerances (the angle compared as an axis, modulo pi)."""
        return (
            abs(self.u - other.u) <= tol_px
            and abs(self.v - other.v) <= tol_px
            and abs(self.width_px - other.width_px) <= tol_px
            and abs(self.jaw_px - other.jaw_px) <= tol_px
            and float(angle_difference(self.angle_rad, other.angle_rad)) <= tol_rad
        )


def to_jacquard_line(rect: Rect, decimals: int = 3) -> str:
    """One Jacquard line ``x;y;theta_deg;opening;jaw`` (index coordinates)."""
    f = f"{{:.{decimals}f}}"
    values = (rect.u - PIXEL_CENTRE_OFFSET, rect.v - PIXEL_CENTRE_OFFSET, math.degrees(rect.angle_rad), rect.width_px, rect.jaw_px)
    return ";".join(f.format(x) for x in values)


def parse_jacquard_line(line: str) -> Rect:
    """The rectangle of one Jacquard line (raises ValueError on a malformed line)."""
    parts = line.strip().split(";")
    if len(parts) != 5:
        raise ValueError(f"Jacquard line needs 5 fields x;y;theta;opening;jaw, got {line.strip()!r}")
    x, y, theta, opening, jaw = (float(p) for p in parts)
    return Rect(x + PIXEL_CENTRE_OFFSET, y + PIXEL_CENTRE_OFFSET, wrap_half_pi(math.radians(theta)), opening, jaw)


def to_cornell_lines(rect: Rect, decimals: int = 3) -> list[str]:
    """Four Cornell lines ``x y`` (index coordinates)."""
    f = f"{{:.{decimals}f}} {{:.{decimals}f}}"
    return [f.format(u - PIXEL_CENTRE_OFFSET, v - PIXEL_CENTRE_OFFSET) for u, v in rect.corners()]


def parse_cornell_text(text: str) -> list[Rect]:
    """All rectangles of a Cornell cpos/cneg file (groups of four ``x y`` lines).

    A group with a non-numeric value (the original Cornell files have a few NaN) is skipped,
    as GG-CNN does.
    """
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if len(lines) % 4:
        raise ValueError(f"Cornell file has {len(lines)} lines, not a multiple of 4")
    out = []
    for k in range(0, len(lines), 4):
        try:
            pts = [[float(v) + PIXEL_CENTRE_OFFSET for v in ln.split()[:2]] for ln in lines[k : k + 4]]
        except ValueError:
            continue
        if not np.all(np.isfinite(pts)):
            continue
        out.append(Rect.from_corners(pts))
    return out
