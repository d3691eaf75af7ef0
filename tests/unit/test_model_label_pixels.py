"""Positives painted only on the grasped instance's pixels (model/maps.py owners, train.label_pixels)."""

import dataclasses

import numpy as np
import pytest

from bingrasp.common.dataset_layout import scene_dirs
from bingrasp.model.augment import AugmentConfig, _cv_matrix, make_sample, view_matrix
from bingrasp.model.data import load_scene
from bingrasp.model.depth_io import Normaliser
from bingrasp.model.maps import rasterise
from bingrasp.scene.synthetic import make_dataset, top_down_plane


def _two_instances():
    """A 60 x 80 instance map: instance 1 left of column 40, instance 2 right of it; a grasp on 1 reaching into 2."""
    instance_map = np.ones((60, 80), np.int64)
    instance_map[:, 40:] = 2
    rect = (34.5, 30.5, 0.0, 45.0, 16.0)  # centre third: columns 27..41, two of them on instance 2
    return instance_map, rect


def test_a_rectangle_paints_only_its_own_instance_with_owners():
    instance_map, rect = _two_instances()
    plain = rasterise([rect], instance_map.shape).quality > 0
    owned = rasterise([rect], instance_map.shape, owners=(instance_map, [1])).quality > 0
    assert (plain & (instance_map == 2)).sum() > 0  # without owners the label spills onto the neighbour
    assert not (owned & (instance_map == 2)).any()
    assert np.array_equal(owned, plain & (instance_map == 1))  # the rest of the centre third is kept


def test_the_centre_pixel_stays_painted_off_its_instance():
    instance_map, _ = _two_instances()
    rect = (45.5, 30.5, 0.0, 30.0, 10.0)  # centre on instance 2, the grasp said to be on 1
    owned = rasterise([rect], instance_map.shape, owners=(instance_map, [1])).quality > 0
    assert owned[30, 45] and owned.sum() == 1


def test_owners_of_the_wrong_shape_are_refused():
    instance_map, rect = _two_instances()
    with pytest.raises(ValueError, match="one instance id per rectangle"):
        rasterise([rect, rect], instance_map.shape, owners=(instance_map, [1]))
    with pytest.raises(ValueError, match="instance map"):
        rasterise([rect], (30, 40), owners=(instance_map, [1]))


def test_a_bad_label_pixels_option_names_itself():
    with pytest.raises(ValueError, match="label_pixels"):
        AugmentConfig(label_pixels="everywhere")


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    ds = make_dataset(
        tmp_path_factory.mktemp("owners") / "ds",
        top_down_plane(scenes=2, width=192, height=144, focal_px=185.0, camera_distance_m=(0.6, 0.6), seed=5),
    )
    scene = load_scene(scene_dirs(ds)[0])
    wide = scene.rects.copy()
    wide[:, 3:5] *= 3.0  # openings and jaws three times as large: their centre thirds reach off the objects
    return dataclasses.replace(scene, rects=wide, cache={})


def test_augmented_samples_paint_positives_only_on_the_grasped_instances(scene):
    """Through rotation and zoom: with grasped_object no positive pixel (bar grasp centres) lies off every grasped
    instance, while the plain rectangles of the same crop do put some there."""
    import cv2

    spilled = 0
    for seed in range(6):
        by_mode = {}
        for mode in ("rectangle", "grasped_object"):
            cfg = AugmentConfig(crop_size=96, focus_grasps=1.0, label_pixels=mode)
            by_mode[mode] = make_sample(scene, np.random.default_rng(seed), cfg, Normaliser(), 150.0)
        A = view_matrix(np.random.default_rng(seed), scene, AugmentConfig(crop_size=96, focus_grasps=1.0), True)
        warped = cv2.warpAffine(scene.instance_mask.astype(np.float32), _cv_matrix(A), (96, 96), flags=cv2.INTER_NEAREST)
        rects = by_mode["grasped_object"].rects
        centres = np.zeros((96, 96), bool)
        centres[np.floor(rects[:, 1]).astype(int).clip(0, 95), np.floor(rects[:, 0]).astype(int).clip(0, 95)] = True
        grasped = np.isin(warped, np.unique(scene.instance_ids))
        owned = by_mode["grasped_object"].y[0] > 0
        assert not (owned & ~grasped & ~centres).any()
        assert owned.any()
        spilled += int(((by_mode["rectangle"].y[0] > 0) & ~grasped).sum())
    assert spilled > 0  # the plain labels of these crops do reach off the objects: the check above can fail
