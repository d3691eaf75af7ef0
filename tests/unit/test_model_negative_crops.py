"""Crops centred on negatives (model/augment.py, train.focus_negatives): on the carrier, packaging and distractors, each alike."""

import numpy as np
import pytest

from bingrasp.model.augment import AugmentConfig, negative_pixel, view_matrix
from bingrasp.model.config import ConfigError, load_config
from bingrasp.model.data import Scene

H, W = 144, 192


def _scene(negative_ids=(1, 3)) -> Scene:
    """A target (instance 2, one grasp) at the left, a large carrier (1) along the bottom, a small distractor (3) at the right."""
    mask = np.zeros((H, W), np.int32)
    mask[100:, :] = 1  # the carrier: 8,832 pixels
    mask[20:40, 20:40] = 2
    mask[30:34, 170:174] = 3  # the distractor: 16 pixels
    rects = np.array([[30.0, 30.0, 0.0, 10.0, 4.0]])
    return Scene(
        "s",
        None,
        np.ones((H, W), np.float32),
        np.eye(3),
        rects,
        np.ones(1),
        np.array(["box"]),
        np.array([2]),
        instance_mask=mask,
        negative_ids=negative_ids,
    )


def _crop_centre(A: np.ndarray, size: int) -> np.ndarray:
    """The source pixel at the crop's centre."""
    return np.linalg.solve(A[:, :2], np.array([size / 2, size / 2]) - A[:, 2])


def test_negative_pixels_lie_on_a_negative_instance_each_instance_alike():
    scene, rng = _scene(), np.random.default_rng(0)
    picks = np.array([negative_pixel(rng, scene) for _ in range(600)])
    labels = scene.instance_mask[picks[:, 1].astype(int), picks[:, 0].astype(int)]
    assert set(labels.tolist()) == {1, 3}  # never the target, never the unlabelled table
    assert abs(np.mean(labels == 3) - 0.5) < 0.07  # the 16-pixel distractor as often as the carrier
    assert negative_pixel(rng, _scene(negative_ids=())) is None
    assert negative_pixel(rng, _scene(negative_ids=(9,))) is None  # an instance out of view


def test_crop_shares_follow_focus_grasps_and_focus_negatives():
    scene, size = _scene(), 24
    cfg = AugmentConfig(crop_size=size, focus_grasps=0.5, focus_negatives=0.5, rotation_rad=0.0, zoom_min=1.0, zoom_max=1.0)
    rng = np.random.default_rng(1)
    centres = np.array([_crop_centre(view_matrix(rng, scene, cfg, augment=True), size) for _ in range(400)])
    near_grasp = np.hypot(centres[:, 0] - 30, centres[:, 1] - 30) <= size / 2 * np.sqrt(2) / 2 + 1e-6
    labels = scene.instance_mask[centres[:, 1].astype(int), np.minimum(centres[:, 0].astype(int), W - 1)]
    assert abs(near_grasp.mean() - 0.5) < 0.08 and abs(np.isin(labels, [1, 3]).mean() - 0.5) < 0.08
    assert not (near_grasp & np.isin(labels, [1, 3])).any()


def test_the_default_draws_no_negative_crop_and_the_shares_are_checked():
    scene, size = _scene(), 24
    base = dict(crop_size=size, rotation_rad=0.0, zoom_min=1.0, zoom_max=1.0)
    a = [view_matrix(np.random.default_rng(2), scene, AugmentConfig(**base), augment=True) for _ in range(3)]
    b = [view_matrix(np.random.default_rng(2), scene, AugmentConfig(**base, focus_negatives=0.0), augment=True) for _ in range(3)]
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    with pytest.raises(ValueError, match="at most 1"):
        AugmentConfig(focus_grasps=0.8, focus_negatives=0.3)
    with pytest.raises(ConfigError, match="focus_negatives"):
        load_config("quick", overrides={"focus_grasps": 0.9, "focus_negatives": 0.2})
