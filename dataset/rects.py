"""2D grasp rectangles: corners, and the Jacquard and Cornell text formats.

bingrasp's rectangle (schemas/scene_annotation.schema.json, ``grasps[].rect``):
``center_px`` (u, v) with the centre of pixel (0, 0) at (0.5, 0.5); ``angle_rad`` the
direction of the closing axis (finger to finger) from +u towards +v, i.e. clockwise on
screen because v points down, wrapped to (-pi/2, pi/2]; ``width_px`` the opening along
the closing axis; ``jaw_px`` the finger size across it.

Both grasp formats use pixel *index* coordinates (x = column, y = row, the centre of
pixel (0, 0) at (0, 0)), so every export subtracts 0.5 from u and v and every import
adds it back.

**Jacquard** (``*_grasps.txt``): one grasp per line, ``x;y;theta;opening;jaw``, theta in
degrees. theta has the same sign as ``angle_rad``: measured from +x (right) towards +y
(down), clockwise on screen. Readers such as GG-CNN and GR-ConvNet negate it to get
their anticlockwise angle (``Grasp(center=(y, x), angle=-theta)``); a grasp they write
back with ``to_jacquard`` has the same theta again.

**Cornell** (``pcd####cpos.txt`` / ``cneg.txt``): four lines ``x y`` per rectangle, the
corners in this order, with d = (cos a, sin a) the closing axis and n = (-sin a, cos a)
the jaw axis (d turned by +90 deg, clockwise on screen)::

    p0 = c - w/2 d - j/2 n      p0 -> p1 runs along the closing axis (length = opening w)
    p1 = c + w/2 d - j/2 n      p1 -> p2 is a finger's edge           (length = jaw j)
    p2 = c + w/2 d + j/2 n
    p3 = c - w/2 d + j/2 n

This is the order GG-CNN's ``load_from_cornell_file`` reads (angle and opening from
p0 -> p1, jaw from p1 -> p2) and the order its ``Grasp.as_gr`` writes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

PIXEL_CENTRE_OFFSET = 0.5
"""bingrasp pixel (u, v) minus this = the index coordinates of Jacquard and Cornell."""


def wrap_half_turn(angle: float) -> float:
    """An axis angle (radians) wrapped to (-pi/2, pi/2]."""
    return math.pi / 2 - ((math.pi / 2 - float(angle)) % math.pi)


@dataclass(frozen=True)
class Rect:
    """A grasp rectangle in bingrasp's convention (pixels, radians)."""

    u: float
    v: float
    angle_rad: float
    width_px: float
    jaw_px: float

    @classmethod
    def from_annotation(cls, rect: dict) -> "Rect":
        u, v = rect["center_px"]
        return cls(float(u), float(v), float(rect["angle_rad"]), float(rect["width_px"]), float(rect["jaw_px"]))

    def corners(self) -> np.ndarray:
        """(4, 2) corners (u, v) in the Cornell order above, bingrasp pixel coordinates."""
        c = np.array([self.u, self.v])
        d = np.array([math.cos(self.angle_rad), math.sin(self.angle_rad)])
        n = np.array([-d[1], d[0]])
        hw, hj = self.width_px / 2, self.jaw_px / 2
        return np.array([c - hw * d - hj * n, c + hw * d - hj * n, c + hw * d + hj * n, c - hw * d + hj * n])

    @classmethod
    def from_corners(cls, corners) -> "Rect":
        """The rectangle of four corners (u, v) in the Cornell order."""
        p = np.asarray(corners, dtype=float).reshape(4, 2)
        c = p.mean(axis=0)
        along = p[1] - p[0]
        jaw = p[2] - p[1]
        return cls(float(c[0]), float(c[1]), wrap_half_turn(math.atan2(along[1], along[0])), float(np.hypot(*along)), float(np.hypot(*jaw)))

    def close_to(self, other: "Rect", tol_px: float = 1e-3, tol_rad: float = 1e-4) -> bool:
        """Same rectangle within tolerances (the angle compared as an axis, modulo pi)."""
        dang = abs(wrap_half_turn(self.angle_rad - other.angle_rad))
        return (
            abs(self.u - other.u) <= tol_px
            and abs(self.v - other.v) <= tol_px
            and abs(self.width_px - other.width_px) <= tol_px
            and abs(self.jaw_px - other.jaw_px) <= tol_px
            and dang <= tol_rad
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
    return Rect(x + PIXEL_CENTRE_OFFSET, y + PIXEL_CENTRE_OFFSET, wrap_half_turn(math.radians(theta)), opening, jaw)


def to_cornell_lines(rect: Rect, decimals: int = 3) -> list[str]:
    """Four Cornell lines ``x y`` (index coordinates)."""
    f = f"{{:.{decimals}f}} {{:.{decimals}f}}"
    return [f.format(u - PIXEL_CENTRE_OFFSET, v - PIXEL_CENTRE_OFFSET) for u, v in rect.corners()]


def parse_cornell_text(text: str) -> list[Rect]:
    """All rectangles of a Cornell cpos/cneg file (groups of four ``x y`` lines).

    A group with a non-numeric value (the original Cornell files have a few NaN) is
    skipped, as GG-CNN does.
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
