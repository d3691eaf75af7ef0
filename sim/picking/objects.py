"""Held-out objects for the picking benchmark: pybullet_data's random_urdfs and primitives.

The default test split follows pybullet's own examples: random_urdfs whose number ends
in 0 (000, 010, ..., 990). Primitives (boxes, cylinders) come in sizes drawn from
``size_range_m``, so a run can keep them apart from the sizes used for training.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet_data


@dataclass(frozen=True)
class ObjectSpec:
    """One object to place: a URDF or a primitive, with its mass (kg)."""

    name: str
    urdf: str | None = None
    primitive: str | None = None  # "box" or "cylinder"
    size_m: tuple = ()  # box: full extents x, y, z; cylinder: radius, height
    mass_kg: float = 0.1
    scale: float = 0.0  # URDF: loaded at this global scale; 0: scaled at load to fit the stroke (the classic world)


def random_urdf_test_split() -> list:
    """Paths of random_urdfs/XX0/XX0.urdf (100 objects)."""
    root = Path(pybullet_data.getDataPath()) / "random_urdfs"
    paths = [root / f"{i:03d}" / f"{i:03d}.urdf" for i in range(0, 1000, 10)]
    return [str(p) for p in paths if p.is_file()]


def sample_objects(
    count: int, rng: np.random.Generator, primitive_share: float = 0.3, size_range_m=(0.03, 0.06), mass_range_kg=(0.05, 0.3)
) -> list:
    """``count`` held-out object specs: random_urdfs test split and primitives."""
    urdfs = random_urdf_test_split()
    specs = []
    for k in range(count):
        mass = float(rng.uniform(*mass_range_kg))
        if not urdfs or rng.random() < primitive_share:
            if rng.random() < 0.5:
                size = tuple(float(s) for s in rng.uniform(*size_range_m, size=3))
                specs.append(ObjectSpec(name=f"box_{k}", primitive="box", size_m=size, mass_kg=mass))
            else:
                radius = float(rng.uniform(size_range_m[0] / 2, size_range_m[1] / 2))
                specs.append(
                    ObjectSpec(name=f"cylinder_{k}", primitive="cylinder", size_m=(radius, float(rng.uniform(*size_range_m))), mass_kg=mass)
                )
        else:
            path = urdfs[int(rng.integers(len(urdfs)))]
            specs.append(ObjectSpec(name=Path(path).stem, urdf=path, mass_kg=mass))
    return specs
