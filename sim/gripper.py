"""Parallel-jaw gripper specs and the URDF built from them (Franka Panda hand by default).

A gripper is a small :class:`GripperSpec` (metres, kilograms, newtons). The hand
frame has its origin at the flange, +z pointing from the hand towards the
fingertips (the approach direction) and the fingers moving along y: finger 1 on
the -y side, finger 2 on the +y side, each opening by ``q`` in ``[0, stroke/2]``
(the inner pad faces are at y = -q and y = +q). The grasp frame of the library
(origin midway between the pads, same axes) is ``T_hand_grasp``.

The URDF is generated from the spec (boxes for the palm, the finger bodies and the
pads, which is what a fast and robust PyBullet contact needs) so another parallel
gripper is one more spec, from the built-in table or a ``[gripper]`` TOML section.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np

from ..common.atomic import write_text_atomic


@dataclass(frozen=True)
class GripperSpec:
    """Geometry and limits of a two-finger parallel gripper (metres, kg, N, m/s)."""

    name: str = "franka_panda_hand"
    stroke_m: float = 0.08  # full opening: 0..40 mm per finger
    finger_width_m: float = 0.021  # pad size along the hand x axis (measured on the Panda collision mesh)
    pad_length_m: float = 0.018  # pad size along the approach axis z, at the fingertip
    pad_thickness_m: float = 0.008  # pad size along the closing axis y
    finger_length_m: float = 0.0538  # finger base to fingertip along z
    finger_recess_m: float = 0.006  # how far the finger body behind the pad stands back from the pad face
    finger_base_z_m: float = 0.0584  # finger joint origin above the flange
    palm_size_m: tuple = (0.063, 0.204, 0.0584)  # palm box x, y, z (z from the flange to the finger base)
    force_continuous_n: float = 70.0
    force_peak_n: float = 140.0
    hand_mass_kg: float = 0.73
    finger_mass_kg: float = 0.05
    finger_speed_m_s: float = 0.1  # closing speed per finger used by the simulation
    pad_friction: float = 1.0  # multiplies the object's friction in PyBullet's combination rule

    def __post_init__(self):
        checks = {
            "stroke_m": self.stroke_m > 0,
            "finger_width_m": self.finger_width_m > 0,
            "pad_length_m": 0 < self.pad_length_m <= self.finger_length_m,
            "pad_thickness_m": self.pad_thickness_m > 0,
            "force_continuous_n": 0 < self.force_continuous_n <= self.force_peak_n,
            "palm_size_m": len(self.palm_size_m) == 3 and min(self.palm_size_m) > 0,
            "finger_speed_m_s": self.finger_speed_m_s > 0,
        }
        bad = [k for k, ok in checks.items() if not ok]
        if bad:
            raise ValueError(f"gripper {self.name!r}: invalid value for {', '.join(bad)} (see GripperSpec in sim/gripper.py)")

    @property
    def pad_centre_z_m(self) -> float:
        """Height of the pad centres above the flange (the grasp frame origin)."""
        return self.finger_base_z_m + self.finger_length_m - self.pad_length_m / 2

    @property
    def T_hand_grasp(self) -> np.ndarray:
        T = np.eye(4)
        T[2, 3] = self.pad_centre_z_m
        return T

    def to_dict(self) -> dict:
        d = asdict(self)
        d["palm_size_m"] = list(self.palm_size_m)
        return d

    def library_dict(self) -> dict:
        """The gripper block of a library object file."""
        d = self.to_dict()
        d["finger_depth_m"] = self.pad_length_m
        d["T_hand_grasp"] = self.T_hand_grasp.tolist()
        return d


PANDA = GripperSpec()
BUILTIN_GRIPPERS = {PANDA.name: PANDA, "panda": PANDA}


def gripper_from_config(values: dict | None) -> GripperSpec:
    """A spec from a ``[gripper]`` table: ``base = "panda"`` plus any field to override."""
    values = dict(values or {})
    base_name = values.pop("base", PANDA.name)
    if base_name not in BUILTIN_GRIPPERS:
        raise ValueError(f"[gripper] base = {base_name!r} is unknown; known: {', '.join(sorted(BUILTIN_GRIPPERS))}")
    known = {f.name for f in fields(GripperSpec)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ValueError(f"[gripper] unknown key(s) {', '.join(unknown)}; known: {', '.join(sorted(known | {'base'}))}")
    if "palm_size_m" in values:
        values["palm_size_m"] = tuple(float(v) for v in values["palm_size_m"])
    return replace(BUILTIN_GRIPPERS[base_name], **values)


def _box(name: str, size, xyz, colour: str) -> str:
    s = " ".join(f"{v:.6f}" for v in size)
    o = " ".join(f"{v:.6f}" for v in xyz)
    return (
        f'    <visual name="{name}"><origin xyz="{o}"/><geometry><box size="{s}"/></geometry>'
        f'<material name="{colour}"/></visual>\n'
        f'    <collision name="{name}"><origin xyz="{o}"/><geometry><box size="{s}"/></geometry></collision>\n'
    )


def _finger_link(spec: GripperSpec, name: str, side: float) -> str:
    """Finger link in its joint frame (origin on the closing axis at the finger base); side = -1 or +1."""
    t, w, L, pl = spec.pad_thickness_m, spec.finger_width_m, spec.finger_length_m, spec.pad_length_m
    pad_y = side * t / 2
    body_len = L - pl
    body_y = side * (spec.finger_recess_m + t / 2)
    inertia = spec.finger_mass_kg * (w * w + L * L) / 12
    return (
        f'  <link name="{name}">\n'
        '    <contact><lateral_friction value="{f}"/><spinning_friction value="1.0"/><rolling_friction value="0.0"/></contact>\n'.format(
            f=spec.pad_friction
        )
        + f'    <inertial><origin xyz="0 {body_y:.6f} {L / 2:.6f}"/><mass value="{spec.finger_mass_kg}"/>'
        f'<inertia ixx="{inertia:.3e}" ixy="0" ixz="0" iyy="{inertia:.3e}" iyz="0" izz="{inertia:.3e}"/></inertial>\n'
        + _box("pad", (w, t, pl), (0, pad_y, L - pl / 2), "pad")
        + _box("body", (w, t, body_len), (0, body_y, body_len / 2), "finger")
        + "  </link>\n"
    )


def urdf_text(spec: GripperSpec) -> str:
    """The URDF of a floating hand with two prismatic fingers (inertial origin at the flange)."""
    px, py, pz = spec.palm_size_m
    inertia = spec.hand_mass_kg * (px * px + py * py) / 12
    q_max = spec.stroke_m / 2
    joints = ""
    for name, side in (("finger_1", -1.0), ("finger_2", 1.0)):
        joints += (
            f'  <joint name="{name}_joint" type="prismatic">\n'
            f'    <parent link="hand"/><child link="{name}"/>\n'
            f'    <origin xyz="0 0 {spec.finger_base_z_m:.6f}"/><axis xyz="0 {side:.0f} 0"/>\n'
            f'    <limit lower="0" upper="{q_max:.6f}" effort="{spec.force_peak_n}" velocity="{spec.finger_speed_m_s}"/>\n'
            "  </joint>\n"
        )
    return (
        '<?xml version="1.0"?>\n'
        f"<!-- generated by bingrasp.sim.gripper from the {spec.name} spec; do not edit -->\n"
        f'<robot name="{spec.name}">\n'
        '  <material name="hand"><color rgba="0.9 0.9 0.9 1"/></material>\n'
        '  <material name="finger"><color rgba="0.8 0.8 0.8 1"/></material>\n'
        '  <material name="pad"><color rgba="0.2 0.2 0.2 1"/></material>\n'
        '  <link name="hand">\n'
        f'    <inertial><origin xyz="0 0 0"/><mass value="{spec.hand_mass_kg}"/>'
        f'<inertia ixx="{inertia:.3e}" ixy="0" ixz="0" iyy="{inertia:.3e}" iyz="0" izz="{inertia:.3e}"/></inertial>\n'
        + _box("palm", (px, py, pz), (0, 0, pz / 2), "hand")
        + "  </link>\n"
        + _finger_link(spec, "finger_1", -1.0)
        + _finger_link(spec, "finger_2", 1.0)
        + joints
        + "</robot>\n"
    )


def write_urdf(spec: GripperSpec, folder: str | Path) -> Path:
    """Write the spec's URDF into ``folder`` (atomic) and return its path."""
    path = Path(folder) / f"{spec.name}.urdf"
    text = urdf_text(spec)
    if not path.is_file() or path.read_text(encoding="utf-8") != text:
        write_text_atomic(path, text)
    return path
