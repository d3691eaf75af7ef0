"""The success criterion on cases whose answer is known."""

import numpy as np
import pytest

from bingrasp.sim.parameters import TrialParams

pytestmark = pytest.mark.pybullet

TOP_DOWN = np.eye(4)
TOP_DOWN[:3, :3] = np.column_stack([[1, 0, 0], [0, -1, 0], [0, 0, -1]])


def params(mass, force, friction, error=(0,) * 6):
    return TrialParams(mass_kg=mass, force_n=force, lateral_friction=friction, spinning_friction=0.001, pose_error=tuple(error))


def test_centred_grasp_on_a_light_cube_holds(cube_world):
    rng = np.random.default_rng(0)
    for _ in range(5):  # with the gripper's pose error as well
        err = np.concatenate([rng.uniform(-0.002, 0.002, 3), rng.uniform(-0.035, 0.035, 3)])
        out = cube_world.run_trial(TOP_DOWN, 0.066, 0.05, params(0.1, 30.0, 0.6, err))
        assert out.success, out
    assert np.linalg.norm(cube_world.object_in_grasp_frame()) < 0.01  # still centred between the pads


def test_near_zero_friction_on_a_heavy_cube_drops(cube_world):
    out = cube_world.run_trial(TOP_DOWN, 0.066, 0.05, params(1.0, 20.0, 0.02))
    assert not out.success and out.failure.startswith("dropped")
    # and the same cube with good friction holds: the friction decided, not chance
    assert cube_world.run_trial(TOP_DOWN, 0.066, 0.05, params(1.0, 20.0, 0.8)).success


def test_slip_limit_of_force_and_friction(cube_world):
    # weight plus shake needs about m (g + a) / (2 mu) of grip force: 0.3 kg, mu 0.3 -> about 8 N
    weak = cube_world.run_trial(TOP_DOWN, 0.066, 0.05, params(0.3, 3.0, 0.3))
    strong = cube_world.run_trial(TOP_DOWN, 0.066, 0.05, params(0.3, 40.0, 0.3))
    assert not weak.success and strong.success


def test_trial_outcomes_are_repeatable(cube_world):
    p = params(0.2, 12.0, 0.4, (0.001, -0.001, 0.0, 0.01, 0.0, -0.02))
    first = [cube_world.run_trial(TOP_DOWN, 0.066, 0.05, p) for _ in range(3)]
    assert len({(o.success, o.failure) for o in first}) == 1  # reset, not reloaded, and nothing carries over
