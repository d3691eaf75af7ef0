"""Depth sensor intrinsics presets (no bpy).

Values are nominal, computed from the data sheets' horizontal depth field of view at
the native depth resolution (square pixels, principal point at the image centre; the
vertical FOV listed is the data sheet's, for reference); a real unit differs
by a few pixels, so give your calibration with ``[camera] intrinsics = "custom"``.
How each sensor degrades depth (noise, shadows, dropout, quantisation, range) is in
scene/sensor_models.py.
"""

from __future__ import annotations

import numpy as np

from ..common.camera import Intrinsics

__all__ = ["Intrinsics", "PRESET_NAMES", "preset_description", "preset_intrinsics"]


# name: (width, height, horizontal FOV deg, vertical FOV deg, description)
_FOV_PRESETS = {
    "realsense_d435": (848, 480, 87.0, 58.0, "Intel RealSense D435 depth, 848x480"),
    "realsense_d435_720p": (1280, 720, 87.0, 58.0, "Intel RealSense D435 depth, 1280x720"),
    "realsense_d415": (1280, 720, 65.0, 40.0, "Intel RealSense D415 depth, 1280x720"),
    "realsense_l515": (640, 480, 70.0, 55.0, "Intel RealSense L515 depth, 640x480 (VGA)"),
    "realsense_l515_xga": (1024, 768, 70.0, 55.0, "Intel RealSense L515 depth, 1024x768 (XGA)"),
    "kinect_azure_nfov": (640, 576, 75.0, 65.0, "Azure Kinect NFOV unbinned depth, 640x576"),
    "kinect_v1": (640, 480, 57.8, 45.0, "Primesense / Kinect v1 structured light, 640x480 (IR camera, f ~580 px)"),
    "photoneo_phoxi_m": (1032, 772, 48.8, 34.6, "Photoneo PhoXi 3D Scanner M, 1032x772 (half resolution)"),
    "vga_60deg": (640, 480, 60.0, 46.8, "generic 640x480 camera with a 60 deg horizontal FOV"),
}

PRESET_NAMES = tuple(_FOV_PRESETS)


def preset_description(name: str) -> str:
    return _FOV_PRESETS[name][4]


def preset_intrinsics(name: str) -> Intrinsics:
    """Nominal intrinsics of sensor preset ``name`` (see :data:`PRESET_NAMES`)."""
    try:
        w, h, hfov, vfov, _ = _FOV_PRESETS[name]
    except KeyError:
        raise KeyError(f"unknown sensor preset {name!r}; known: {', '.join(PRESET_NAMES)}") from None
    fx = (w / 2.0) / np.tan(np.radians(hfov) / 2.0)
    return Intrinsics(float(fx), float(fx), w / 2.0, h / 2.0, w, h)
