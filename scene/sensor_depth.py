"""Sensor readings written beside a scene's exact depth (numpy only).

``[camera] sensor_depth`` names sensor models (scene/sensor_models.py); each scene then also
holds ``depth_<sensor>.npy``: float32 z-depth in metres, 0 where that sensor reads nothing,
made from the exact depth at the scene camera's focal length and principal point with a
stream seeded by the scene's seed and the sensor's name (the same scene and seed give the
same reading). The annotation lists them under ``files.sensor_depth`` ({sensor: file name}).
Training reads the exact depth and applies sensor models itself (model/augment.py), so one
dataset serves many sensors; the written readings are for users who train or test elsewhere.
"""

from __future__ import annotations

import numpy as np

from ..common.seeding import derive_rng
from .sensor_models import apply_sensor, sensor_model


def sensor_file(name: str) -> str:
    """File name of sensor ``name``'s reading inside a scene folder."""
    return f"depth_{sensor_model(name).name}.npy"


def sensor_readings(depth_m: np.ndarray, K, names, scene_seed: int) -> dict[str, np.ndarray]:
    """{sensor name: float32 (H, W) reading} of exact z-depth ``depth_m`` (m, 0 = no surface) seen through ``K`` (3x3)."""
    K = np.asarray(K, dtype=float)
    focal = float(np.sqrt(K[0, 0] * K[1, 1]))
    out = {}
    for name in names:
        model = sensor_model(name)
        rng = derive_rng(int(scene_seed), "sensor_depth", model.name)
        out[model.name] = apply_sensor(depth_m, model, rng, focal_px=focal, cx=float(K[0, 2]), cy=float(K[1, 2]))
    return out
