"""The picture of picking attempts: which attempts it shows and how it crops them."""

from types import SimpleNamespace

import numpy as np

from bingrasp.picking.report import _crop_to_carrier, attempts_picture, choose_panels, example_attempts

K = np.array([[100.0, 0, 40], [0, 100.0, 30], [0, 0, 1]])


def attempt(success, reason, depth=True):
    T = np.eye(4)
    T[:3, 3] = [0.0, 0.0, 0.5]
    return SimpleNamespace(
        success=success, reason=reason, depth=np.full((60, 80), 0.6, np.float32) if depth else None, T_cam_grasp=T, width_m=0.03
    )


def test_one_picked_and_one_failed_attempt_per_group_in_run_order():
    examples = {}
    example_attempts(examples, "ggcnn pile", [attempt(True, "picked"), attempt(True, "picked"), attempt(False, "slipped on lift")])
    example_attempts(examples, "ggcnn pile", [attempt(False, "hand hit the carrier")])  # a later round: the first failure stays
    example_attempts(examples, "highest pile", [attempt(False, "landed on an object", depth=False), attempt(False, "closed on nothing")])
    labels = [label for label, _ in choose_panels(examples)]
    assert labels == ["ggcnn pile: picked", "ggcnn pile: slipped on lift", "highest pile: closed on nothing"]
    assert [label for label, _ in choose_panels(examples, max_panels=2)] == labels[:2]


def test_crop_keeps_the_carrier_and_drops_the_ground_around_it():
    depth = np.full((60, 80), 0.60, np.float32)  # the ground
    depth[10:40, 20:70] = 0.50  # the carrier, 10 cm above it
    depth[0, 0] = 0.0  # a hole
    r0, r1, c0, c1 = _crop_to_carrier(depth, margin_px=2)
    assert (r0, r1, c0, c1) == (8, 42, 18, 72)
    flat = np.full((60, 80), 0.6, np.float32)
    assert _crop_to_carrier(flat, margin_px=0) == (0, 60, 0, 80)  # nothing raised: the whole view
    assert _crop_to_carrier(np.zeros((60, 80), np.float32)) == (0, 60, 0, 80)  # no reading at all: the whole view


def test_picture_is_written_with_the_chosen_panels(tmp_path):
    examples = {}
    example_attempts(examples, "random packed", [attempt(True, "picked"), attempt(False, "slipped on lift")])
    path = attempts_picture(tmp_path / "attempts.png", choose_panels(examples), K)
    assert path.exists() and path.stat().st_size > 1000
    assert attempts_picture(tmp_path / "none.png", [], K) is None and not (tmp_path / "none.png").exists()
