"""The plain description of one scene (no bpy): what Blender builds, simulates and renders.

Frames: world z up, carrier outer bottom at z = 0; ``T_world_cam`` is the OpenCV
camera (x right, y down, z forward); a light shines along its local -z.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .carrier_geometry import CarrierSpec
from .sensors import Intrinsics


@dataclass
class InstanceSpec:
    """One body in the scene: a library object, a packaging piece or the carrier."""

    instance_id: int
    category: str  # "object" | "packaging" | "carrier" | "distractor" (no grasp labels)
    kind: str  # object id, "flips", "crumpled" or "carrier"
    object_id: str | None
    class_id: int
    vertices: np.ndarray  # (N, 3) metres in the instance frame
    faces: np.ndarray
    T_world_drop: np.ndarray  # 4x4: where sampling placed the body, the release pose of the drop
    mass_kg: float = 0.0
    friction: float = 0.5
    restitution: float = 0.0
    material: dict = field(default_factory=dict)
    dynamic: bool = True
    T_world_settled: np.ndarray | None = None  # 4x4 once physics ran (None before; static bodies keep their drop pose)

    @property
    def T_world_obj(self) -> np.ndarray:
        """The body's pose now: the settled pose once physics ran, else the drop pose (read-only; set one of the two)."""
        return self.T_world_drop if self.T_world_settled is None else self.T_world_settled

    @property
    def radius(self) -> float:
        return float(np.linalg.norm(self.vertices, axis=1).max())

    def world_vertices(self) -> np.ndarray:
        T = self.T_world_obj
        return self.vertices @ T[:3, :3].T + T[:3, 3]


@dataclass(frozen=True)
class LightSpec:
    light_type: str
    T_world_light: np.ndarray
    power_w: float
    temperature_k: float
    color: tuple
    size_m: float
    spot_angle_rad: float

    def to_dict(self) -> dict:
        return {
            "type": self.light_type,
            "T_world_light": np.asarray(self.T_world_light).tolist(),
            "power_w": self.power_w,
            "temperature_k": self.temperature_k,
            "color": list(self.color),
            "size_m": self.size_m,
            "spot_angle_rad": self.spot_angle_rad if self.light_type == "SPOT" else None,
        }


@dataclass(frozen=True)
class CameraSpec:
    intrinsics: Intrinsics
    T_world_cam: np.ndarray  # OpenCV camera frame
    preset: str | None
    clip_start_m: float
    clip_end_m: float
    tilt_rad: float = 0.0
    yaw_rad: float = 0.0
    tilt_azimuth_rad: float = 0.0  # direction (from world +x) of the camera's horizontal offset from the look-at point
    height_m: float = 0.0  # camera above the carrier floor, vertically (after fitting)
    look_at: tuple = (0.0, 0.0, 0.0)  # world point on the optical axis (m)
    look_at_fraction: float = 0.0  # drawn fraction of the carrier's inner half size the look-at point was drawn in
    fitted: bool = False  # raised until the carrier's opening was in view
    carrier_in_view: float = 1.0  # fraction of points along the carrier's rim that project into the image

    @property
    def K(self) -> np.ndarray:
        return self.intrinsics.K

    def to_dict(self) -> dict:
        i = self.intrinsics
        return {
            "K": i.K.tolist(),
            "width": i.width,
            "height": i.height,
            "T_world_cam": np.asarray(self.T_world_cam).tolist(),
            "preset": self.preset,
            "clip_m": [self.clip_start_m, self.clip_end_m],
            "tilt_rad": self.tilt_rad,
            "yaw_rad": self.yaw_rad,
            "tilt_azimuth_rad": self.tilt_azimuth_rad,
            "height_m": self.height_m,
            "look_at_m": [float(x) for x in self.look_at],
            "look_at_fraction": self.look_at_fraction,
            "fitted": bool(self.fitted),
            "carrier_in_view": self.carrier_in_view,
        }


@dataclass
class ScenePlan:
    """Everything sampled for one scene attempt."""

    carrier: CarrierSpec
    carrier_instance: InstanceSpec
    instances: list  # InstanceSpec of objects and packaging (dynamic)
    lights: list
    camera: CameraSpec
    ambient: float
    ground_color: tuple
    attempt: int = 0
    settle: object = None  # bl_physics.SettleResult once simulated
    table: object = None  # surroundings.TableSpec, or None: the carrier stands on the floor
    surroundings: list = field(default_factory=list)  # static InstanceSpec around the carrier (outside distractors)
    sampled: dict = field(default_factory=dict)  # sampled parameters not held elsewhere (requested counts, ...), for the annotation

    def all_instances(self) -> list:
        return [self.carrier_instance, *self.instances, *self.surroundings]
