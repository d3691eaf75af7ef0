"""One pinhole-intrinsics type for the add-on, the network and the picking benchmark."""

import json

import numpy as np
import pytest

from bingrasp.common.camera import Intrinsics


def test_parse_numbers_with_and_without_the_image_size():
    assert Intrinsics.parse("600,610,320.5,240") == Intrinsics(600.0, 610.0, 320.5, 240.0)
    both = Intrinsics.parse("600,610,320,240,640,480", need_size=True)
    assert (both.width, both.height) == (640, 480)
    np.testing.assert_allclose(both.K, [[600, 0, 320], [0, 610, 240], [0, 0, 1]])


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("600,610,320", "fx,fy,cx,cy"),
        ("six hundred", "fx,fy,cx,cy"),
        ("0,610,320,240", "positive"),
        ("missing.json", "not found"),
    ],
)
def test_bad_intrinsics_name_the_input_and_the_form(text, fragment):
    with pytest.raises(ValueError) as err:
        Intrinsics.parse(text)
    assert fragment in str(err.value) and text in str(err.value)


def test_size_can_be_required():
    with pytest.raises(ValueError, match="image size"):
        Intrinsics.parse("600,610,320,240", need_size=True)


def test_from_json_k_or_a_scene_annotation(tmp_path):
    k_file = tmp_path / "k.json"
    k_file.write_text(json.dumps({"K": [[500, 0, 80], [0, 500, 60], [0, 0, 1]]}))
    assert Intrinsics.parse(str(k_file)) == Intrinsics(500.0, 500.0, 80.0, 60.0)
    annotation = tmp_path / "annotation.json"
    annotation.write_text(json.dumps({"camera": {"K": [[500, 0, 80], [0, 501, 60], [0, 0, 1]], "width": 160, "height": 120}}))
    assert Intrinsics.parse(str(annotation), need_size=True) == Intrinsics(500.0, 501.0, 80.0, 60.0, 160, 120)
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    with pytest.raises(ValueError, match="broken.json: not readable as JSON"):
        Intrinsics.parse(str(broken))
    empty = tmp_path / "empty.json"
    empty.write_text("{}")
    with pytest.raises(ValueError, match="no 'K'"):
        Intrinsics.parse(str(empty))


def test_scaling_keeps_the_field_of_view():
    cam = Intrinsics(200.0, 200.0, 80.0, 60.0, 160, 120)
    half = cam.scaled(0.5)
    assert half == Intrinsics(100.0, 100.0, 40.0, 30.0, 80, 60)
    assert half.as_dict() == {"fx": 100.0, "fy": 100.0, "cx": 40.0, "cy": 30.0, "width": 80, "height": 60}
    with pytest.raises(ValueError, match="image size"):
        Intrinsics(1.0, 1.0, 0.5, 0.5).scaled(2.0)


def test_top_down_grasp_pose_back_projects_the_pixel_and_turns_the_jaw():
    from bingrasp.common.camera import top_down_grasp_pose

    K = Intrinsics(500.0, 400.0, 320.0, 240.0).K
    T = top_down_grasp_pose(420.0, 200.0, np.pi / 2, 0.8, K)
    np.testing.assert_allclose(T[:3, 3], [0.16, -0.08, 0.8])  # (100 px / 500) * 0.8, (-40 px / 400) * 0.8
    np.testing.assert_allclose(T[:3, 1], [0.0, 1.0, 0.0], atol=1e-12)  # closing along +v
    np.testing.assert_allclose(T[:3, 2], [0.0, 0.0, 1.0])  # approach along the optical axis
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.linalg.det(T[:3, :3]) > 0
