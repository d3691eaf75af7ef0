"""Balance over grasp types (model/balance.py): the approach class, known weights and shares, the report and its lines."""

import math

import numpy as np
import pytest

from bingrasp.model.balance import balance_lines, balance_report, crop_shares, grasp_type, grasp_weights, imbalance
from bingrasp.model.data import Scene


def pose(angle_deg: float) -> list:
    """T_cam_grasp whose approach (+z) is ``angle_deg`` from the camera's +z (turned about x)."""
    a = math.radians(angle_deg)
    return [[1, 0, 0, 0], [0, math.cos(a), -math.sin(a), 0], [0, math.sin(a), math.cos(a), 0.5], [0, 0, 0, 1]]


def test_grasp_type_by_approach_angle():
    assert [grasp_type(pose(a)) for a in (0, 29.9, 30.1, 59.9, 60.1, 90, 170)] == [
        "top_down",
        "top_down",
        "oblique",
        "oblique",
        "side",
        "side",
        "side",
    ]
    assert grasp_type(None) == grasp_type([[1, 0]]) == grasp_type([[0] * 4, [0] * 4, [0, 0, float("nan"), 0], [0] * 4]) == "unknown"


def test_objects_and_types_weights():
    ids = np.array([1, 1, 1, 2])
    types = np.array(["top_down", "top_down", "oblique", "top_down"], dtype=object)
    # instance 1 gets 1/2: 1/4 to its two top-down grasps (1/8 each), 1/4 to its oblique one; instance 2 gets 1/2
    np.testing.assert_allclose(grasp_weights(ids, "objects+types", types), [0.125, 0.125, 0.25, 0.5])
    np.testing.assert_allclose(grasp_weights(ids, "objects", types), [1 / 6, 1 / 6, 1 / 6, 0.5])
    np.testing.assert_allclose(grasp_weights(ids, "grasps", types), [0.25] * 4)
    np.testing.assert_allclose(grasp_weights(ids, "objects+types"), grasp_weights(ids, "objects"))  # no types: one kind
    assert grasp_weights(np.zeros(0), "objects+types", np.zeros(0)).size == 0


def test_shares_by_type_before_and_after():
    scenes = [
        (np.array([1, 1, 1, 2]), np.array(["box", "box", "box", "ring"]), np.array(["top_down", "top_down", "oblique", "top_down"])),
        (np.array([5, 5, 5, 5]), np.array(["box"] * 4), np.array(["top_down"] * 3 + ["side"])),
    ]
    assert crop_shares(scenes, "grasps", by="type") == pytest.approx({"top_down": (0.75 + 0.75) / 2, "oblique": 0.25 / 2, "side": 0.25 / 2})
    assert crop_shares(scenes, "objects+types", by="type") == pytest.approx(
        {"top_down": (0.75 + 0.5) / 2, "oblique": 0.25 / 2, "side": 0.5 / 2}
    )
    assert crop_shares(scenes, "objects+types") == pytest.approx({"box": (0.5 + 1) / 2, "ring": 0.5 / 2})
    assert crop_shares([s[:2] for s in scenes], "objects") == crop_shares(scenes, "objects")  # pairs still read
    assert imbalance(crop_shares(scenes, "objects+types", by="type")) == pytest.approx(0.625 / 0.125)


def test_report_keeps_objects_and_types_and_prints_both():
    def scene(ids, objs, types):
        n = len(ids)
        return Scene(
            "s", None, np.zeros((8, 8)), np.eye(3), np.zeros((n, 5)), np.ones(n), np.array(objs), np.array(ids), grasp_types=np.array(types)
        )

    scenes = [scene([1, 1, 1, 2], ["box", "box", "box", "ring"], ["top_down", "top_down", "oblique", "top_down"])]
    rep = balance_report(scenes, "objects+types")
    assert rep["crop_share"]["grasps"] == pytest.approx({"box": 0.75, "ring": 0.25})
    assert rep["crop_share_by_type"]["objects+types"] == pytest.approx({"top_down": 0.75, "oblique": 0.25})
    assert rep["max_over_min_by_type"] == pytest.approx({"grasps": 3.0, "objects+types": 3.0})
    assert rep["max_over_min"] == pytest.approx({"grasps": 3.0, "objects+types": 1.0})
    lines = balance_lines(rep)
    assert len(lines) == 3 and "crops by object (2 objects" in lines[0] and "crops by grasp type (2 grasp types" in lines[1]
    assert "top_down 75 -> 75 %" in lines[2] and "oblique 25 -> 25 %" in lines[2]
    old = {k: v for k, v in rep.items() if "by_type" not in k}  # a model.json of an older version
    assert len(balance_lines(old)) == 1
