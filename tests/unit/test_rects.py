"""The one rectangle projection (common/rects.py) against known answers."""

import numpy as np
import pytest

from bingrasp.common import frames, rects


def _grasp_through(K, pad_a_px, pad_b_px, z_a, z_b):
    """T_cam_grasp whose two finger points land exactly on pixels pad_a_px, pad_b_px at depths z_a, z_b."""
    Kinv = np.linalg.inv(K)
    a = Kinv @ np.array([*pad_a_px, 1.0]) * z_a
    b = Kinv @ np.array([*pad_b_px, 1.0]) * z_b
    y = (b - a) / np.linalg.norm(b - a)
    z = np.cross(np.cross(y, [0.0, 0.0, 1.0]), y)
    z /= np.linalg.norm(z)
    if z[2] < 0:
        z = -z
    T = frames.make_transform(np.column_stack([np.cross(y, z), y, z]), (a + b) / 2)
    return T, float(np.linalg.norm(b - a))


@pytest.mark.parametrize("fy", [600.0, 1200.0])  # square and tall pixels
def test_opening_is_the_distance_between_the_pads_in_the_image(fy):
    """Off-axis, tilted grasp: the two pads appear at (100, 200) and (140, 230), so the opening is 50 px at 36.87 deg."""
    K = np.array([[600.0, 0, 320], [0, fy, 240], [0, 0, 1]])
    T, width_m = _grasp_through(K, (100.0, 200.0), (140.0, 230.0), 0.5, 0.8)
    r = rects.project_grasp(K, T, width_m, 0.02)
    assert r["width_px"] == pytest.approx(50.0, abs=1e-9)
    assert r["angle_rad"] == pytest.approx(np.arctan2(30.0, 40.0), abs=1e-12)
    # the derivative at the origin (the add-on's projection before) misses the pads by several pixels here
    origin, axis = T[:3, 3], T[:3, 1]
    z = origin[2]
    du = K[0, 0] * (axis[0] * z - origin[0] * axis[2]) / z**2
    dv = K[1, 1] * (axis[1] * z - origin[1] * axis[2]) / z**2
    derivative_width = width_m * np.hypot(du, dv)
    assert abs(derivative_width - 50.0) > 2.0


def test_jaw_follows_the_pixel_aspect_across_the_closing_axis():
    K = np.array([[500.0, 0, 320], [0, 1000.0, 240], [0, 0, 1]])
    along_u = frames.make_transform(np.column_stack([[0, -1.0, 0], [1.0, 0, 0], [0, 0, 1.0]]), [0, 0, 0.5])
    r = rects.project_grasp(K, along_u, 0.04, 0.02)
    assert r["width_px"] == pytest.approx(0.04 * 500 / 0.5)
    assert r["jaw_px"] == pytest.approx(0.02 * 1000 / 0.5)  # the jaw runs along v, where pixels are twice as dense


def test_wrap_and_corner_round_trip():
    assert rects.wrap_half_pi(-np.pi / 2) == pytest.approx(np.pi / 2)
    assert isinstance(rects.wrap_half_pi(0.3), float)
    np.testing.assert_allclose(rects.wrap_half_pi(np.array([np.pi, 0.75 * np.pi])), [0.0, -0.25 * np.pi], atol=1e-12)
    r = np.array([100.0, 50.0, 0.4, 30.0, 10.0])
    np.testing.assert_allclose(rects.from_corners(rects.corners(r)), r, atol=1e-9)
    # known corners: 30 px along the jaw's closing axis (u at angle 0), 10 px across it
    np.testing.assert_allclose(rects.corners([100.0, 50.0, 0.0, 30.0, 10.0]), [[85, 45], [115, 45], [115, 55], [85, 55]])
    many = np.array([r, [10.0, 20.0, -1.2, 8.0, 4.0], [0.0, 0.0, np.pi / 2, 1.0, 2.0]])
    assert rects.corners(many).shape == (3, 4, 2)  # a batch: one (4, 2) per rectangle, as one at a time gives them
    np.testing.assert_allclose(rects.corners(many), [rects.corners(one) for one in many], atol=1e-12)
    assert rects.iou(r, r) == pytest.approx(1.0)
    assert rects.project_grasps(np.eye(3), np.zeros((0, 4, 4)), [], 0.02)["width_px"].shape == (0,)
