"""The depth sensors bingrasp can imitate: one :class:`SensorModel` per preset, with the data sheets and papers behind it.

:data:`SENSOR_MODELS` is the table (RealSense D415, D435 and L515, Azure Kinect NFOV,
Kinect v1 / Primesense, Photoneo PhoXi M); :func:`sensor_model` looks a preset up by name or
by the name of an intrinsics preset of the same sensor. What the fields do to a depth image
is in scene/sensor_models.py (:func:`~bingrasp.scene.sensor_models.apply_sensor`). Where no
figure is published (ToF illuminator offsets, some dropout angles) the value is an estimate
and its ``source`` says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SensorModel", "SENSOR_MODELS", "SENSOR_NAMES", "sensor_model", "sensors_for_depth"]


@dataclass(frozen=True)
class SensorModel:
    """How one depth sensor degrades exact depth; lengths in metres, pixels of the sensor's native image."""

    name: str
    kind: str  # "stereo", "structured_light", "tof"
    description: str
    native_focal_px: float  # focal length of the native depth image (noise and quantisation are in its pixels)
    baseline_m: float  # stereo baseline / projector (illuminator) offset from the depth camera
    baseline_dir: int  # +1: the second camera / projector sits towards +u of the depth image, -1 towards -u
    z_min_m: float
    z_max_m: float
    noise_model: str  # see axial_sigma
    noise_params: tuple[float, ...]
    lateral_px: float  # lateral noise std, native pixels
    subpixel_steps: int  # disparity quantisation 1/steps px (0: the sensor does not measure disparity)
    depth_unit_m: float  # output depth unit (0: float output)
    flying_p: float  # probability that a pixel on a depth discontinuity reads a foreground/background mix
    steep_start_deg: float  # dropout on steep surfaces starts at this angle of incidence ...
    steep_full_deg: float  # ... and every pixel is lost beyond this one
    dark_albedo: float = 0.1  # below this albedo pixels are lost (linearly more towards 0)
    specular_p: float = 0.7  # probability that a pixel of the specular mask is lost
    source: str = ""

    def __post_init__(self):
        if self.kind not in ("stereo", "structured_light", "tof"):
            raise ValueError(f"sensor {self.name}: kind must be stereo, structured_light or tof, got {self.kind!r}")
        if self.noise_model not in _NOISE_ARGS:
            raise ValueError(f"sensor {self.name}: noise_model must be one of {tuple(_NOISE_ARGS)}, got {self.noise_model!r}")
        if len(self.noise_params) != _NOISE_ARGS[self.noise_model]:
            raise ValueError(f"sensor {self.name}: noise_model {self.noise_model} takes {_NOISE_ARGS[self.noise_model]} parameters")
        if not 0 < self.z_min_m < self.z_max_m:
            raise ValueError(f"sensor {self.name}: need 0 < z_min_m < z_max_m")
        if self.baseline_dir not in (-1, 1):
            raise ValueError(f"sensor {self.name}: baseline_dir must be +1 or -1")

    @property
    def disparity_based(self) -> bool:
        return self.subpixel_steps > 0


_NOISE_ARGS = {"nguyen2012": 0, "stereo": 1, "linear": 2, "triangulation": 2}


def _fx(width: int, hfov_deg: float) -> float:
    return (width / 2.0) / np.tan(np.radians(hfov_deg) / 2.0)


def _realsense_d400(name: str, description: str, width: int, hfov_deg: float, baseline_m: float, z_min_m: float, source: str):
    """An Intel RealSense D4xx active-stereo camera: Intel's RMS error with 0.08 px subpixel, 1/32 px disparity steps, 1 mm unit."""
    return SensorModel(
        name,
        "stereo",
        description,
        _fx(width, hfov_deg),
        baseline_m,
        +1,
        z_min_m,
        4.0,
        "stereo",
        (0.08,),
        0.5,
        32,
        0.001,
        0.2,
        75.0,
        88.0,
        source=source,
    )


SENSOR_MODELS: dict[str, SensorModel] = {
    m.name: m
    for m in (
        _realsense_d400(
            "realsense_d415",
            "Intel RealSense D415: active stereo, 55 mm baseline, 1280x720",
            1280,
            65.0,
            0.055,
            0.45,
            source="D400 data sheet (baseline, min-Z at full resolution), Intel RMS error z^2 s/(f b) with s = 0.08 px, 1/32 px subpixel",
        ),
        _realsense_d400(
            "realsense_d435",
            "Intel RealSense D435: active stereo, 50 mm baseline, 848x480",
            848,
            87.0,
            0.050,
            0.2,
            source="D400 data sheet (baseline, min-Z at 848x480), Intel RMS error z^2 s/(f b) with s = 0.08 px, 1/32 px subpixel",
        ),
        SensorModel(
            "realsense_l515",
            "tof",
            "Intel RealSense L515: LiDAR (ToF), 640x480, 0.25 mm depth unit",
            _fx(640, 70.0),
            0.02,
            +1,
            0.25,
            9.0,
            "linear",
            (0.002, 0.0005),
            0.3,
            0,
            0.00025,
            0.5,
            75.0,
            88.0,
            source="L515 data sheet: precision 2.5 mm (1 sigma) at 1 m to 6.5 mm at 9 m; emitter offset ~2 cm estimated",
        ),
        SensorModel(
            "kinect_azure_nfov",
            "tof",
            "Azure Kinect NFOV unbinned: ToF, 640x576",
            _fx(640, 75.0),
            0.02,
            -1,
            0.5,
            3.86,
            "linear",
            (0.001, 0.001),
            0.3,
            0,
            0.001,
            0.5,
            75.0,
            88.0,
            source="Azure Kinect DK hardware spec (NFOV unbinned 0.5-3.86 m); noise ~1-3 mm up to 2 m as measured by "
            "Tolgyessy et al. 2021; illuminator offset ~2 cm estimated",
        ),
        SensorModel(
            "kinect_v1",
            "structured_light",
            "Primesense / Kinect v1: structured light, 75 mm baseline, 640x480",
            _fx(640, 57.8),
            0.075,
            +1,
            0.5,
            4.0,
            "nguyen2012",
            (),
            0.8,
            8,
            0.001,
            0.1,
            70.0,
            85.0,
            source="Nguyen, Izadi, Lovell 2012 (axial and lateral noise); Khoshelham & Elberink 2012 (1/8 px disparity, 75 mm baseline)",
        ),
        SensorModel(
            "photoneo_phoxi_m",
            "structured_light",
            "Photoneo PhoXi 3D Scanner M: structured light, 1032x772",
            _fx(1032, 48.8),
            0.35,
            +1,
            0.458,
            1.118,
            "triangulation",
            (0.0001, 0.65),
            0.2,
            0,
            0.0,
            0.05,
            65.0,
            80.0,
            source="PhoXi M data sheet: range 458-1118 mm, z noise 0.1 mm at the 650 mm sweet spot; baseline ~350 mm estimated",
        ),
    )
}

_ALIASES = {"primesense": "kinect_v1", "realsense_d435_720p": "realsense_d435", "realsense_l515_xga": "realsense_l515"}
SENSOR_NAMES = tuple(SENSOR_MODELS)


def sensor_model(name: str) -> SensorModel:
    """The model of sensor ``name`` (a key of :data:`SENSOR_MODELS` or an intrinsics preset of the same sensor)."""
    key = _ALIASES.get(name, name)
    if key not in SENSOR_MODELS:
        raise KeyError(f"unknown sensor model {name!r}; known: {', '.join(SENSOR_NAMES + tuple(_ALIASES))}")
    return SENSOR_MODELS[key]


def sensors_for_depth(z_m: float) -> tuple[str, ...]:
    """Sensors whose valid range holds a working distance of ``z_m`` (all of them when none does)."""
    fit = tuple(n for n, m in SENSOR_MODELS.items() if m.z_min_m <= z_m <= m.z_max_m)
    return fit or SENSOR_NAMES
