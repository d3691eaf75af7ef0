"""The depth-image hand clearance check (picking/clearance.py) on scenes whose answer is known."""

import numpy as np
import pytest

from bingrasp.picking.clearance import ClearanceConfig, HandShape, deepest_free, refine, rotations
from bingrasp.picking.grasps import PixelGrasp
from bingrasp.picking.planning import CameraPlanner
from bingrasp.scene.hand_room import TopDownExecution

F = 500.0
K = np.array([[F, 0.0, 320.0], [0.0, F, 240.0], [0.0, 0.0, 1.0]])
FLOOR = 1.0  # camera 1 m above the floor, looking straight down
HAND = HandShape()
AS_PLANNED = ClearanceConfig(max_rotation_rad=0.0)
AIM_15MM = TopDownExecution(grasp_depth_m=0.015)  # pads 15 mm below the surface seen


def scene(*boxes):
    """Depth (480x640) of a floor at 1 m with box tops ``(x0, x1, y0, y1, height)`` in camera x, y (m)."""
    v, u = np.mgrid[0:480, 0:640] + 0.5
    depth = np.full((480, 640), FLOOR, np.float32)
    for x0, x1, y0, y1, h in boxes:
        d = FLOOR - h
        X, Y = (u - K[0, 2]) * d / F, (v - K[1, 2]) * d / F
        inside = (X >= x0) & (X <= x1) & (Y >= y0) & (Y <= y1)
        depth[inside] = np.minimum(depth[inside], d)
    return depth


def test_a_box_across_its_short_side_fits_at_the_planned_depth():
    depth = scene((-0.05, 0.05, -0.02, 0.02, 0.04))  # 10 x 4 cm box, 4 cm high, under the camera
    top = FLOOR - 0.04
    p = refine(depth, K, 320.0, 240.0, np.pi / 2, top, top + 0.015, [0.08], HAND)  # closing along y: across the 4 cm
    assert p is not None and p.rotation_rad == 0.0
    assert p.depth_m == pytest.approx(top + 0.015)


def test_fingers_landing_on_the_box_are_refused_and_a_rotation_finds_the_short_side():
    depth = scene((-0.05, 0.05, -0.02, 0.02, 0.04))
    top = FLOOR - 0.04
    assert refine(depth, K, 320.0, 240.0, 0.0, top, top + 0.015, [0.08], HAND, AS_PLANNED) is None  # along the 10 cm side
    free = deepest_free(depth, K, 320.0, 240.0, 0.0, 0.08, HAND, top + 0.015)
    assert free == pytest.approx(top - HAND.pad_half_length_m - 0.002, abs=1e-6)  # fingertips stop above the box top
    turned = refine(depth, K, 320.0, 240.0, 0.0, top, top + 0.015, [0.08], HAND)
    # the smallest rotation (15 degree steps) whose 21 mm wide fingers pass the box: at 60 degrees they clear its corners
    assert turned is not None and abs(turned.rotation_rad) == pytest.approx(np.pi / 3)
    assert deepest_free(depth, K, 320.0, 240.0, np.pi / 4, 0.08, HAND, top + 0.015) < top  # 45 degrees: still on the box


def test_a_lower_neighbour_under_a_finger_makes_the_grasp_shallower():
    # target 6 cm high, 4 cm wide in y; a 4.5 cm neighbour right where the +y finger comes down (4-5.8 cm from the centre)
    depth = scene((-0.02, 0.02, -0.02, 0.02, 0.06), (-0.03, 0.03, 0.035, 0.07, 0.045))
    top = FLOOR - 0.06
    p = refine(depth, K, 320.0, 240.0, np.pi / 2, top, top + 0.03, [0.08], HAND)
    assert p is not None
    assert p.depth_m == pytest.approx(FLOOR - 0.045 - HAND.pad_half_length_m - 0.002, abs=1e-6)


def test_the_palm_over_a_carrier_wall_is_refused():
    # a 12 cm wall 8 cm from a 3 cm object along y: the 20 cm palm reaches over it when closing along y, not along x
    depth = scene((-0.015, 0.015, -0.015, 0.015, 0.03), (-0.3, 0.3, 0.08, 0.1, 0.12))
    top = FLOOR - 0.03
    assert refine(depth, K, 320.0, 240.0, np.pi / 2, top, top + 0.015, [0.08], HAND, AS_PLANNED) is None
    assert refine(depth, K, 320.0, 240.0, 0.0, top, top + 0.015, [0.08], HAND, AS_PLANNED) is not None


def test_rotations_smallest_first_without_repeating_the_jaw():
    r = rotations(ClearanceConfig(max_rotation_rad=np.pi / 2, rotation_step_rad=np.pi / 4))
    assert r == pytest.approx([0.0, np.pi / 4, -np.pi / 4, np.pi / 2])
    assert rotations(ClearanceConfig(max_rotation_rad=0.0)) == [0.0]


def test_camera_planner_executes_the_first_proposal_that_fits():
    depth = scene((-0.05, 0.05, -0.02, 0.02, 0.04))
    top = FLOOR - 0.04
    bad = PixelGrasp(320.0, 240.0, 0.0, 40.0)  # jaw along the long side: the fingers land on the box
    good = PixelGrasp(320.0, 240.0, np.pi / 2, 40.0)
    plain = CameraPlanner(lambda *a: [bad, good], AIM_15MM)
    checked = CameraPlanner(lambda *a: [bad, good], AIM_15MM, hand=HAND, clearance=AS_PLANNED)
    assert len(plain(depth, K, None)) == 2
    ((T, width),) = checked(depth, K, None)
    np.testing.assert_allclose(np.abs(T[:3, 1]), [0.0, 1.0, 0.0], atol=1e-12)  # the good one, closing along v
    assert T[2, 3] == pytest.approx(top + 0.015)
    assert width == pytest.approx(40.0 * top / F)
    # with jaw rotations allowed (the default) the bad one follows, turned until its fingers pass the box
    first, turned = CameraPlanner(lambda *a: [bad, good], AIM_15MM, hand=HAND)(depth, K, None)
    np.testing.assert_allclose(first[0], T)
    assert abs(turned[0][1, 1]) > 0.8  # closing mostly along v now


def test_the_jaw_opening_is_the_executors_in_one_place():
    from bingrasp.scene.hand_room import jaw_opening
    from bingrasp.sim.picking.records import PickingConfig

    assert jaw_opening(0.03, 0.08, 0.02, 0.0) == pytest.approx(0.05)  # width plus margin
    assert jaw_opening(0.03, 0.08, 0.02, 0.07) == pytest.approx(0.07)  # at least the minimum
    assert jaw_opening(0.075, 0.08, 0.02, 0.0) == pytest.approx(0.08)  # at most the stroke
    executor, planned = PickingConfig(), TopDownExecution()  # what the benchmark's hand does is what the checks assume
    assert (executor.opening_margin_m, executor.min_opening_m) == (planned.opening_margin_m, planned.min_opening_m)
    assert planned.opening(0.03, HAND) == jaw_opening(0.03, HAND.stroke_m, executor.opening_margin_m, executor.min_opening_m)
