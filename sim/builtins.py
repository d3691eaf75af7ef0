"""Built-in objects, so a simulation needs nothing else: primitives and pybullet_data models.

Primitives (metres): the paper's cube, pyramid and ring, plus cylinder, box, sphere
and a long bar. From pybullet_data (ships with pybullet): duck, lego brick, jenga
block and random object 000. :func:`builtin_mesh` returns a trimesh in metres.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh


@dataclass(frozen=True)
class Builtin:
    name: str
    description: str
    make: Callable[[], trimesh.Trimesh]


def _pyramid() -> trimesh.Trimesh:
    side, height = 0.06, 0.06
    m = trimesh.creation.cone(radius=side / np.sqrt(2), height=height, sections=4)
    m.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 4, [0, 0, 1]))
    return m


def _pybullet_data(relative: str) -> Callable[[], trimesh.Trimesh]:
    def make() -> trimesh.Trimesh:
        import pybullet_data

        from .urdf_mesh import load_urdf_mesh

        return load_urdf_mesh(Path(pybullet_data.getDataPath()) / relative)

    return make


BUILTINS = {
    b.name: b
    for b in (
        Builtin("cube", "cube, 50 mm", lambda: trimesh.creation.box([0.05, 0.05, 0.05])),
        Builtin("pyramid", "square pyramid, 60 mm base, 60 mm high", _pyramid),
        Builtin("ring", "torus, 70 mm centre diameter, 18 mm tube", lambda: trimesh.creation.torus(0.035, 0.009, 48, 16)),
        Builtin("cylinder", "cylinder, 50 mm diameter, 100 mm long", lambda: trimesh.creation.cylinder(0.025, 0.1, sections=40)),
        Builtin("box", "box, 100 x 60 x 35 mm", lambda: trimesh.creation.box([0.1, 0.06, 0.035])),
        Builtin("sphere", "sphere, 60 mm diameter", lambda: trimesh.creation.icosphere(3, 0.03)),
        Builtin("bar", "long bar, 200 x 25 x 25 mm", lambda: trimesh.creation.box([0.2, 0.025, 0.025])),
        Builtin("duck", "pybullet_data duck_vhacd.urdf", _pybullet_data("duck_vhacd.urdf")),
        Builtin("lego", "pybullet_data lego/lego.urdf", _pybullet_data("lego/lego.urdf")),
        Builtin("jenga", "pybullet_data jenga/jenga.urdf", _pybullet_data("jenga/jenga.urdf")),
        Builtin("random_000", "pybullet_data random_urdfs/000", _pybullet_data("random_urdfs/000/000.urdf")),
    )
}


def builtin_mesh(name: str) -> trimesh.Trimesh:
    """The mesh (metres) of built-in object ``name``."""
    if name not in BUILTINS:
        raise KeyError(f"no built-in object {name!r}; known: {', '.join(BUILTINS)}")
    return BUILTINS[name].make()
