"""Parameter intervals of the grasp trials, derived from the object and the gripper, and their sampling.

Mass comes from the object's volume and a density range (goods and packaging),
force from near zero up to the gripper's continuous force, friction from the
materials of goods and packaging; a small pose error of the gripper (grasping
under uncertainty) is drawn per trial. Units: kg, N, m, rad.

Mass and force are drawn log-uniformly by default: whether a grasp slips depends
on their ratio (see :meth:`TrialParams.load_ratio`), so equal steps in log space
spread the trials evenly over the range where the physics decides, instead of
spending most of them at forces where every grasp holds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import TrialsConfig
from .gripper import GripperSpec

G = 9.81


@dataclass(frozen=True)
class ParameterIntervals:
    mass_kg: tuple
    force_n: tuple
    lateral_friction: tuple
    spinning_friction: tuple
    pose_error_m: float
    pose_error_rad: float
    mass_distribution: str = "log-uniform"
    force_distribution: str = "log-uniform"

    def to_dict(self) -> dict:
        return {
            "mass_kg": list(self.mass_kg),
            "force_n": list(self.force_n),
            "mass_distribution": self.mass_distribution,
            "force_distribution": self.force_distribution,
            "lateral_friction": list(self.lateral_friction),
            "spinning_friction": list(self.spinning_friction),
            "pose_error_m": self.pose_error_m,
            "pose_error_rad": self.pose_error_rad,
        }


@dataclass(frozen=True)
class TrialParams:
    """One trial's draw. ``pose_error`` is dx, dy, dz (m), rx, ry, rz (rad) in the grasp frame."""

    mass_kg: float
    force_n: float
    lateral_friction: float
    spinning_friction: float
    pose_error: tuple

    def to_dict(self) -> dict:
        return {
            "mass_kg": round(self.mass_kg, 6),
            "force_n": round(self.force_n, 4),
            "lateral_friction": round(self.lateral_friction, 5),
            "spinning_friction": round(self.spinning_friction, 6),
            "pose_error": [round(v, 6) for v in self.pose_error],
        }

    def load_ratio(self, accel_m_s2: float = G) -> float:
        """Friction force needed to carry the object over the friction force available (>1: slips)."""
        return self.mass_kg * accel_m_s2 / max(2.0 * self.lateral_friction * self.force_n, 1e-9)


def derive_intervals(volume_m3: float, gripper: GripperSpec, cfg: TrialsConfig) -> ParameterIntervals:
    """The intervals for one object (volume in m^3)."""
    if cfg.mass_kg:
        mass = (float(cfg.mass_kg[0]), float(cfg.mass_kg[1]))
    else:
        mass = (volume_m3 * cfg.density_kg_m3[0], volume_m3 * cfg.density_kg_m3[1])
    mass = (max(mass[0], 1e-3), max(mass[1], 1e-3))
    force = (cfg.force_fraction[0] * gripper.force_continuous_n, cfg.force_fraction[1] * gripper.force_continuous_n)
    return ParameterIntervals(
        mass_kg=mass,
        force_n=force,
        lateral_friction=tuple(cfg.lateral_friction),
        spinning_friction=tuple(cfg.spinning_friction),
        pose_error_m=cfg.pose_error_m,
        pose_error_rad=float(np.deg2rad(cfg.pose_error_deg)),
        mass_distribution=cfg.mass_distribution,
        force_distribution=cfg.force_distribution,
    )


def draw(rng: np.random.Generator, interval: tuple, distribution: str) -> float:
    """One value from ``interval`` (low, high): "uniform" or "log-uniform" (needs low > 0)."""
    low, high = float(interval[0]), float(interval[1])
    if distribution == "log-uniform" and low > 0:
        return float(np.exp(rng.uniform(np.log(low), np.log(high))))
    return float(rng.uniform(low, high))


def sample_params(intervals: ParameterIntervals, rng: np.random.Generator, n: int) -> list[TrialParams]:
    """``n`` independent draws: mass and force as their intervals say, the rest uniform, pose error uniform in +-."""
    out = []
    for _ in range(n):
        err_t = rng.uniform(-intervals.pose_error_m, intervals.pose_error_m, 3) if intervals.pose_error_m > 0 else np.zeros(3)
        err_r = rng.uniform(-intervals.pose_error_rad, intervals.pose_error_rad, 3) if intervals.pose_error_rad > 0 else np.zeros(3)
        out.append(
            TrialParams(
                mass_kg=draw(rng, intervals.mass_kg, intervals.mass_distribution),
                force_n=draw(rng, intervals.force_n, intervals.force_distribution),
                lateral_friction=float(rng.uniform(*intervals.lateral_friction)),
                spinning_friction=float(rng.uniform(*intervals.spinning_friction)),
                pose_error=tuple(float(v) for v in np.concatenate([err_t, err_r])),
            )
        )
    return out
