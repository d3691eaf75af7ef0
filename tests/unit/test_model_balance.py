"""Crop balance (model/balance.py): known shares per object, and crops drawn as the weights say."""

import dataclasses

import numpy as np
import pytest

from bingrasp.model.augment import AugmentConfig, view_matrix
from bingrasp.model.balance import crop_shares, grasp_weights, imbalance
from bingrasp.model.data import Scene


def test_objects_mode_gives_each_instance_the_same_weight():
    ids = np.array([4, 4, 4, 4, 4, 4, 4, 4, 4, 7])  # a box with 9 labelled grasps beside a ring with 1
    np.testing.assert_allclose(grasp_weights(ids, "grasps"), np.full(10, 0.1))
    w = grasp_weights(ids, "objects")
    np.testing.assert_allclose([w[:9].sum(), w[9]], [0.5, 0.5])
    assert grasp_weights(np.zeros(0), "objects").size == 0
    with pytest.raises(ValueError, match="balance"):
        grasp_weights(ids, "even")


def test_shares_over_scenes_and_their_imbalance():
    scenes = [
        (np.array([1, 1, 1, 2]), np.array(["box", "box", "box", "ring"])),
        (np.array([5, 6]), np.array(["box", "tube"])),
        (np.zeros(0), np.zeros(0)),  # no positives: draws no focused crop
    ]
    before = crop_shares(scenes, "grasps")
    after = crop_shares(scenes, "objects")
    assert before == pytest.approx({"box": (0.75 + 0.5) / 2, "ring": 0.25 / 2, "tube": 0.5 / 2})
    assert after == pytest.approx({"box": (0.5 + 0.5) / 2, "ring": 0.5 / 2, "tube": 0.5 / 2})
    assert imbalance(before) == pytest.approx(0.625 / 0.125) and imbalance(after) == pytest.approx(2.0)
    assert imbalance({"a": 0.0, "b": 1.0}) == float("inf")


def test_focused_crops_centre_on_each_instance_alike():
    rects = np.array([[20.0 + i, 20.0, 0.0, 10.0, 4.0] for i in range(9)] + [[150.0, 100.0, 0.0, 10.0, 4.0]])
    scene = Scene(
        "s", None, np.ones((144, 192), np.float32), np.eye(3), rects, np.ones(10), np.array(["box"] * 9 + ["ring"]), np.array([1] * 9 + [2])
    )
    shares = {}
    for mode in ("grasps", "objects"):
        cfg = dataclasses.replace(AugmentConfig(crop_size=48, focus_grasps=1.0, rotation_rad=0.0, zoom_min=1.0, zoom_max=1.0), balance=mode)
        rng = np.random.default_rng(0)
        near_ring = 0
        for _ in range(400):
            A = view_matrix(rng, scene, cfg, augment=True)
            centre = np.linalg.solve(A[:, :2], np.array([24.0, 24.0]) - A[:, 2])  # source pixel at the crop's centre
            near_ring += bool(centre[0] > 100)
        shares[mode] = near_ring / 400
    assert abs(shares["grasps"] - 0.1) < 0.05 and abs(shares["objects"] - 0.5) < 0.08
    with pytest.raises(ValueError, match="balance"):
        AugmentConfig(balance="even")
