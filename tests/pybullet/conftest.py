"""Shared fixtures of the PyBullet tests (DIRECT mode, no GUI)."""

import numpy as np
import pytest

pytest.importorskip("pybullet")
trimesh = pytest.importorskip("trimesh")

from bingrasp.sim.config import build_config


@pytest.fixture
def tiny_config():
    """Few directions and exactly 10 trials per candidate: seconds per object."""
    return build_config(
        "quick",
        None,
        {
            "candidates": {"n_azimuth": 4, "n_elevation": 3, "n_roll": 2, "max_candidates": 6},
            "trials": {"min_trials": 10, "max_trials": 10},
            "skeleton": {"target_vertices": 500},
        },
    )


@pytest.fixture
def cube_world(tmp_path):
    """A GraspWorld holding a 50 mm cube (object frame at its centre)."""
    from bingrasp.sim.config import TrialPhysicsConfig
    from bingrasp.sim.gripper import PANDA, write_urdf
    from bingrasp.sim.world import GraspWorld, ObjectBody

    path = tmp_path / "cube.obj"
    trimesh.creation.box([0.05, 0.05, 0.05]).export(path)
    world = GraspWorld(PANDA, TrialPhysicsConfig(), write_urdf(PANDA, tmp_path))
    world.load_object(ObjectBody("cube", (str(path),), np.eye(4), tuple(np.full(3, 0.05**2 / 6)), 0.0433))
    yield world
    world.close()
