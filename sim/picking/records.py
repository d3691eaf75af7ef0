"""The picking benchmark's records: its config (carrier, camera, physics, motion) and what one executed grasp did.

Frames as in world.py: the benchmark's world has z up and the carrier floor's top face at
z = 0; the camera looks straight down from ``camera_height_m`` (OpenCV camera frame).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...common.frames import make_transform
from ...scene.hand_room import TopDownExecution
from ...scene.sensor_models import SENSOR_NAMES
from ..gripper import PANDA, GripperSpec


@dataclass(frozen=True)
class PickingConfig:
    """Carrier, camera, physics and motion of the benchmark (m, kg, N, s, pixels)."""

    # inner length x width x height: a Euro container (600 x 400 mm outside); the Panda palm is 204 mm across, so
    # a 36 x 26 cm carrier left it room only over the middle few centimetres
    carrier_inner_m: tuple = (0.56, 0.36, 0.12)
    packed_gap_m: tuple = (0.025, 0.045)  # "packed": free space between neighbours (a finger is 14 mm thick)
    packed_offset_m: float = 0.03  # "packed": the block's random offset from the carrier centre
    wall_m: float = 0.01
    camera_height_m: float = 0.9  # above the carrier floor
    fx: float = 457.0
    fy: float = 457.0
    cx: float = 320.0
    cy: float = 240.0
    width: int = 640
    height: int = 480
    near_m: float = 0.1
    far_m: float = 2.0
    depth_noise_m: float = 0.0  # std of Gaussian depth noise; 0 = ideal sensor
    dropout: float = 0.0  # share of pixels lost like a real sensor's holes
    sensor: str = ""  # a sensor model (scene/sensor_models.py) that reads the rendered depth; "": the exact depth
    hz: int = 240
    solver_iterations: int = 50
    settle_steps: int = 480
    fit_width_m: float = 0.065  # objects are scaled so their smallest horizontal extent fits the stroke
    force_n: float = 40.0
    pregrasp_offset_m: float = 0.10
    # the hand opens to the planned width plus this (capped at the stroke), but never less than min_opening_m: by
    # default every planner gets the full stroke (the planners' hand checks assume the same, scene/hand_room.py)
    opening_margin_m: float = TopDownExecution.opening_margin_m
    min_opening_m: float = TopDownExecution.min_opening_m
    guard_force_n: float = 10.0  # guarded descent: the hand stops where its contacts push back this hard (0: no guard)
    lift_m: float = 0.25
    lateral_friction: float = 0.8
    gripper: GripperSpec = field(default=PANDA)

    def __post_init__(self):
        if self.sensor and self.sensor not in SENSOR_NAMES:
            raise ValueError(
                f"PickingConfig.sensor: unknown sensor model {self.sensor!r}; use one of {', '.join(SENSOR_NAMES)}, or '' for the exact depth"
            )

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def T_world_cam(self) -> np.ndarray:
        # looking down: camera z = world -z, camera x = world +x, camera y = world -y
        return make_transform(np.diag([1.0, -1.0, -1.0]), [0.0, 0.0, self.camera_height_m])


@dataclass(frozen=True)
class GraspOutcome:
    """What one executed grasp did, phase by phase (body ids of this world; metres)."""

    success: bool
    body: int | None  # the picked body
    touched_on_approach: tuple  # bodies the hand touched before closing (the carrier included)
    hit_carrier: bool  # the hand touched the carrier's floor or walls before closing
    hand_error_m: float  # distance of the hand from its grasp pose when the closing starts (a stopped descent)
    between_fingers: tuple  # objects (not clutter) touched by both fingers after closing
    opening_closed_m: float  # jaw opening after closing (0: closed on nothing)
    pushed_m: float  # largest horizontal displacement of an object left in the carrier
    held_clutter: tuple = ()  # packaging or distractor bodies carried out between the fingers (removed; no success)
    clutter_between: tuple = ()  # packaging or distractor bodies touched by both fingers after closing

    @property
    def reason(self) -> str:
        """One failure class (the first that applies), or "picked".

        "landed on an object": the descent stopped on an object or on clutter. "picked clutter": no object but a
        packaging piece or a distractor was held after the lift (a failure);
        "closed on clutter": the jaw closed on clutter, no object between the fingers, and nothing was carried out.
        """
        if self.success:
            return "picked"
        if self.held_clutter:
            return "picked clutter"
        if self.hand_error_m > 0.01:  # the guarded descent stopped short of the grasp pose
            return "hand hit the carrier" if self.hit_carrier else "landed on an object"
        if self.between_fingers:
            return "slipped on lift"
        if self.clutter_between:
            return "closed on clutter"
        if self.opening_closed_m < 0.004:
            return "closed on nothing"
        return "not between the fingers"
