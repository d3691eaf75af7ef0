"""Pinhole camera intrinsics shared by the Blender side, the network and the picking benchmark.

Pixels, OpenCV convention: +u right, +v down, the centre of pixel (0, 0) at (0.5, 0.5)
in continuous coordinates, so a centred principal point of a W x H image is (W/2, H/2).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Intrinsics:
    """fx, fy, cx, cy in pixels for an image of ``width`` x ``height`` (0: size not given)."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int = 0
    height: int = 0

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def has_size(self) -> bool:
        return self.width > 0 and self.height > 0

    def scaled(self, factor: float) -> Intrinsics:
        """The same camera at ``factor`` times the resolution (pixel edges scale, so cx scales with width)."""
        if not self.has_size:
            raise ValueError("intrinsics without an image size cannot be scaled")
        w = max(1, int(round(self.width * factor)))
        h = max(1, int(round(self.height * factor)))
        sx, sy = w / self.width, h / self.height
        return Intrinsics(self.fx * sx, self.fy * sy, self.cx * sx, self.cy * sy, w, h)

    def as_dict(self) -> dict:
        return {"fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy, "width": self.width, "height": self.height}

    @classmethod
    def from_K(cls, K, width: int = 0, height: int = 0) -> Intrinsics:
        K = np.asarray(K, dtype=float)
        if K.shape != (3, 3):
            raise ValueError(f"K must be 3x3, got shape {K.shape}")
        return cls(float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]), int(width), int(height))

    @classmethod
    def from_camera(cls, camera: dict) -> Intrinsics:
        """From a scene annotation's ``camera`` block (K, width, height)."""
        return cls.from_K(camera["K"], camera.get("width", 0), camera.get("height", 0))

    @classmethod
    def parse(cls, text: str, need_size: bool = False) -> Intrinsics:
        """From 'fx,fy,cx,cy' or 'fx,fy,cx,cy,width,height' (pixels), or a JSON file holding K (3x3,
        with optional width and height) or a scene annotation's camera block."""
        path = Path(text)
        if path.suffix == ".json":
            if not path.is_file():
                raise ValueError(f"intrinsics file {path}: not found")
            try:
                doc = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
                raise ValueError(f"intrinsics file {path}: not readable as JSON ({exc})") from None
            block = doc if isinstance(doc, dict) and "K" in doc else (doc.get("camera", {}) if isinstance(doc, dict) else {})
            if not isinstance(block, dict) or "K" not in block:
                raise ValueError(f"{path}: no 'K' or 'camera.K' in it")
            intrinsics = cls.from_camera(block)
        else:
            try:
                values = [float(v) for v in text.split(",")]
            except ValueError:
                values = []
            if len(values) not in (4, 6):
                raise ValueError(f"intrinsics {text!r}: give 'fx,fy,cx,cy' or 'fx,fy,cx,cy,width,height' in pixels, or a .json file with K")
            fx, fy, cx, cy = values[:4]
            width, height = (int(values[4]), int(values[5])) if len(values) == 6 else (0, 0)
            intrinsics = cls(fx, fy, cx, cy, width, height)
        if min(intrinsics.fx, intrinsics.fy) <= 0:
            raise ValueError(f"intrinsics {text!r}: focal lengths must be positive")
        if need_size and not intrinsics.has_size:
            raise ValueError(f"intrinsics {text!r}: the image size is needed too (fx,fy,cx,cy,width,height)")
        return intrinsics


def image_direction(angle_rad: float, K) -> tuple[np.ndarray, float]:
    """The camera-frame unit vector (z = 0) of the image direction at ``angle_rad`` (from +u towards
    +v) and the metres one pixel along it spans per metre of depth.

    With square pixels the vector is (cos a, sin a, 0) and the span 1 / f; with fx != fy both
    follow the pixel aspect (a pixel step (cos a, sin a) is (cos a / fx, sin a / fy) m at 1 m depth).
    """
    K = np.asarray(K, dtype=float)
    if K[0, 0] == K[1, 1]:  # exact for square pixels
        return np.array([np.cos(angle_rad), np.sin(angle_rad), 0.0]), 1.0 / K[0, 0]
    step = np.array([np.cos(angle_rad) / K[0, 0], np.sin(angle_rad) / K[1, 1], 0.0])
    span = float(np.linalg.norm(step))
    return step / span, span


def pixel_length_to_m(length_px: float, angle_rad: float, z_m: float, K) -> float:
    """Metres spanned at depth ``z_m`` by ``length_px`` pixels along the image direction ``angle_rad``."""
    K = np.asarray(K, dtype=float)
    if K[0, 0] == K[1, 1]:
        return float(length_px) * float(z_m) / K[0, 0]
    return float(length_px) * float(z_m) * image_direction(angle_rad, K)[1]


def top_down_grasp_pose(u: float, v: float, angle_rad: float, z_m: float, K) -> np.ndarray:
    """T_cam_grasp (4x4) of a grasp approaching along the optical axis at pixel (u, v), depth ``z_m``.

    Grasp frame: +z the camera's +z (the approach), +y the closing axis in the image plane along
    the image direction ``angle_rad`` (from +u towards +v; :func:`image_direction`), +x = y x z;
    the origin is the back-projected pixel.
    """
    K = np.asarray(K, dtype=float)
    y_axis = image_direction(angle_rad, K)[0]
    z_axis = np.array([0.0, 0.0, 1.0])
    T = np.eye(4)
    T[:3, :3] = np.column_stack([np.cross(y_axis, z_axis), y_axis, z_axis])
    T[:3, 3] = [(u - K[0, 2]) * z_m / K[0, 0], (v - K[1, 2]) * z_m / K[1, 1], z_m]
    return T
