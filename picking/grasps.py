"""Planar grasps in pixels and their conversion to top-down grasps in the camera frame.

A :class:`PixelGrasp` follows the 2D rectangle convention of the scene annotation
schema: centre (u, v) in pixels, ``angle_rad`` the direction of the closing axis in the
image from +u towards +v, ``width_px`` the opening. Camera frame: OpenCV (x right,
y down, z forward). The grasp frame (schemas/grasp_library_object.schema.json): +z the
approach (here the camera's optical axis), +y the closing axis, x = y cross z.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.camera import pixel_length_to_m, top_down_grasp_pose
from ..common.rects import wrap_half_pi
from ..scene.hand_room import pixel_depth


@dataclass(frozen=True)
class PixelGrasp:
    """A ranked planar grasp proposal."""

    u: float
    v: float
    angle_rad: float
    width_px: float
    quality: float = 1.0


@dataclass(frozen=True)
class CameraGrasp:
    """A top-down grasp in the camera frame: pose (4x4, metres) and opening (m)."""

    T_cam_grasp: np.ndarray
    width_m: float
    surface_depth_m: float


def to_camera_grasp(grasp: PixelGrasp, depth: np.ndarray, K: np.ndarray, grasp_below_surface_m: float = 0.015) -> CameraGrasp:
    """Back-project a pixel grasp to a top-down grasp in the camera frame.

    The grasp centre lies ``grasp_below_surface_m`` beyond the surface seen at its pixel
    (so the finger pads close around the top of the object); the opening in metres is
    the pixel width at the surface depth.
    """
    K = np.asarray(K, dtype=float)
    z_surface = pixel_depth(depth, grasp.u, grasp.v)
    T = top_down_grasp_pose(grasp.u, grasp.v, grasp.angle_rad, z_surface + grasp_below_surface_m, K)
    width_m = pixel_length_to_m(grasp.width_px, grasp.angle_rad, z_surface, K)
    return CameraGrasp(T_cam_grasp=T, width_m=float(width_m), surface_depth_m=z_surface)


def to_pixel_grasp(T_cam_grasp: np.ndarray, width_m: float, K: np.ndarray, quality: float = 1.0) -> PixelGrasp:
    """Project a grasp pose back to a planar pixel grasp (inverse of :func:`to_camera_grasp` for top-down grasps)."""
    K = np.asarray(K, dtype=float)
    p = np.asarray(T_cam_grasp)[:3, 3]
    u, v = K[0, 0] * p[0] / p[2] + K[0, 2], K[1, 1] * p[1] / p[2] + K[1, 2]
    closing = np.asarray(T_cam_grasp)[:3, 1]
    angle = float(np.arctan2(closing[1] * K[1, 1], closing[0] * K[0, 0]))  # the closing axis as an image direction
    angle = wrap_half_pi(angle)
    width_px = width_m / pixel_length_to_m(1.0, angle, p[2], K)
    return PixelGrasp(u=float(u), v=float(v), angle_rad=angle, width_px=float(width_px), quality=quality)
