"""Projected silhouette areas (addon/silhouette.py) against known answers."""

import numpy as np

from bingrasp.scene import shapes, silhouette
from bingrasp.scene.plan import CameraSpec
from bingrasp.scene.sensors import Intrinsics

CAM = CameraSpec(Intrinsics(100.0, 100.0, 80.0, 60.0, 160, 120), np.eye(4), None, 0.05, 10.0)  # OpenCV camera at the origin


def _square(side, z):
    h = side / 2
    v = np.array([[-h, -h, z], [h, -h, z], [h, h, z], [-h, h, z]])
    return v, np.array([[0, 1, 2], [0, 2, 3]])


def test_a_square_facing_the_camera_covers_its_projected_area():
    v, f = _square(0.2, 1.0)  # 20 x 20 px, edges on pixel borders
    assert silhouette.unoccluded_pixels(v, f, CAM) == 400
    v, f = _square(0.2, 2.0)  # twice as far: a quarter of the area
    assert silhouette.unoccluded_pixels(v, f, CAM) == 100
    assert silhouette.unoccluded_pixels(v, f[:, ::-1], CAM) == 100  # either winding


def test_a_box_counts_its_outline_once_and_a_large_one_is_subsampled_like_the_rays():
    v, f = shapes.box((0.2, 0.2, 0.2))
    assert silhouette.unoccluded_pixels(v + [0, 0, 1.1], f, CAM) == 400  # front face 20 x 20 px, nothing counted twice
    big = silhouette.unoccluded_pixels(v * 5 + [0, 0, 1.5], f, CAM, max_rays=1000)  # front face 100 x 100 px, every 4th pixel sampled
    assert big == 100 * 100


def test_behind_the_camera_or_off_the_image_is_left_to_the_rays():
    v, f = _square(0.2, 1.0)
    assert silhouette.unoccluded_pixels(v - [0, 0, 1.5], f, CAM) is None  # half behind: projection cannot answer
    assert silhouette.unoccluded_pixels(v + [5.0, 0, 0], f, CAM) == 0  # beside the image
