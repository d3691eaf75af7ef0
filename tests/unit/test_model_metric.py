"""The rectangle metric on hand-made cases with known answers (model/rect.py, model/metric.py)."""

import numpy as np
import pytest

from bingrasp.common.rects import angle_difference, corners, intersection_area, iou, wrap_half_pi
from bingrasp.model.metric import MetricConfig, accuracy, evaluate_image, grasp_success, match_matrix

GT = np.array([100.0, 80.0, 0.3, 60.0, 20.0])  # centre (100, 80), closing axis 0.3 rad, 60 px opening, 20 px jaw


def moved(rect, du=0.0, dv=0.0, dangle=0.0, width=None, jaw=None):
    r = np.array(rect, dtype=float)
    r[0] += du
    r[1] += dv
    r[2] = wrap_half_pi(r[2] + dangle)
    if width is not None:
        r[3] = width
    if jaw is not None:
        r[4] = jaw
    return r


def along(rect, d):
    """Shift by d pixels along the closing axis."""
    return moved(rect, d * np.cos(rect[2]), d * np.sin(rect[2]))


def test_iou_of_offset_squares_is_one_seventh():
    a = np.array([0.0, 0.0, 0.0, 10.0, 10.0])
    b = np.array([5.0, 5.0, 0.0, 10.0, 10.0])
    assert intersection_area(a, b) == pytest.approx(25.0)
    assert iou(a, b) == pytest.approx(25.0 / 175.0)


def test_iou_is_rotation_invariant_and_symmetric():
    a, b = GT, along(moved(GT, dangle=0.2), 7.0)
    assert iou(a, b) == pytest.approx(iou(b, a))
    turn = lambda r, t: np.array([r[0] * np.cos(t) - r[1] * np.sin(t), r[0] * np.sin(t) + r[1] * np.cos(t), r[2] + t, r[3], r[4]])  # noqa: E731
    assert iou(turn(a, 1.1), turn(b, 1.1)) == pytest.approx(iou(a, b))


def test_corners_span_width_and_jaw():
    c = corners(GT)
    assert np.linalg.norm(c[1] - c[0]) == pytest.approx(60.0)
    assert np.linalg.norm(c[2] - c[1]) == pytest.approx(20.0)
    assert c.mean(axis=0) == pytest.approx(GT[:2])


def test_exact_match():
    matches, ious = match_matrix([GT], [GT])
    assert matches[0, 0] and ious[0, 0] == pytest.approx(1.0)


@pytest.mark.parametrize("shift, expected_iou, ok", [(30.0, 30 / 90, True), (40.0, 20 / 100, False), (-30.0, 30 / 90, True)])
def test_shift_along_closing_axis(shift, expected_iou, ok):
    pred = along(GT, shift)
    assert iou(pred, GT) == pytest.approx(expected_iou)
    assert grasp_success([pred], [GT])[0] == ok


def test_shift_across_closing_axis():
    pred = moved(GT, -np.sin(GT[2]) * 13.0, np.cos(GT[2]) * 13.0)  # 13 of 20 px jaw: overlap 7 px, IoU 7/33
    assert iou(pred, GT) == pytest.approx(7 / 33)
    assert not grasp_success([pred], [GT])[0]
    pred = moved(GT, -np.sin(GT[2]) * 6.0, np.cos(GT[2]) * 6.0)  # overlap 14 px, IoU 14/26
    assert iou(pred, GT) == pytest.approx(14 / 26)
    assert grasp_success([pred], [GT])[0]


@pytest.mark.parametrize("degrees, ok", [(29.0, True), (-29.0, True), (31.0, False), (-31.0, False), (180.0, True), (90.0, False)])
def test_rotation(degrees, ok):
    pred = moved(GT, dangle=np.deg2rad(degrees))
    if abs(degrees) in (29.0, 31.0):
        assert iou(pred, GT) > 0.25  # so only the angle decides
    assert grasp_success([pred], [GT])[0] == ok


def test_rotated_180_is_the_same_rectangle():
    pred = GT.copy()
    pred[2] = GT[2] + np.pi  # not wrapped on purpose
    assert iou(pred, GT) == pytest.approx(1.0)
    assert angle_difference(pred[2], GT[2]) == pytest.approx(0.0, abs=1e-12)


def test_angle_wraps_across_plus_minus_half_pi():
    a = moved(GT, dangle=0.0)
    a[2], b = 1.5, GT.copy()
    b[2] = -1.5
    assert angle_difference(1.5, -1.5) == pytest.approx(np.pi - 3.0)
    assert grasp_success([a], [b])[0]


def test_three_times_too_wide():
    # same jaw: the ground truth lies inside the prediction, IoU 1/3 > 0.25: a match (the metric's known leniency)
    wide = moved(GT, width=3 * GT[3])
    assert iou(wide, GT) == pytest.approx(1 / 3)
    assert grasp_success([wide], [GT])[0]
    # three times larger in both directions (jaw grows with width, as GG-CNN draws it): IoU 1/9, no match
    big = moved(GT, width=3 * GT[3], jaw=3 * GT[4])
    assert iou(big, GT) == pytest.approx(1 / 9)
    assert not grasp_success([big], [GT])[0]


def test_top_k_and_accuracy():
    miss, hit = moved(GT, du=200.0), along(GT, 5.0)
    res = evaluate_image("a", [miss, hit], [GT])
    assert res.matched == (False, True)
    assert not res.success_at(1) and res.success_at(2) and res.first_match_rank == 2
    other = evaluate_image("b", [hit], [GT])
    empty = evaluate_image("c", [hit], np.zeros((0, 5)))
    assert accuracy([res, other, empty], 1) == pytest.approx(0.5)  # the image without ground truth is not scored
    assert accuracy([res, other, empty], 2) == pytest.approx(1.0)


def test_any_of_several_ground_truths():
    gts = [moved(GT, du=150.0), GT]
    assert grasp_success([along(GT, 3.0)], gts)[0]


def test_config_changes_thresholds():
    pred = moved(GT, dangle=np.deg2rad(25.0))
    assert grasp_success([pred], [GT])[0]
    assert not grasp_success([pred], [GT], MetricConfig(max_angle_rad=np.deg2rad(20.0)))[0]
    with pytest.raises(ValueError, match="min_iou"):
        MetricConfig(min_iou=1.5)


def test_ground_truth_fed_back_scores_100_percent(tmp_path):
    from bingrasp.common.dataset_layout import scene_dirs
    from bingrasp.model.data import GraspFilter, load_scene
    from bingrasp.scene.synthetic import make_dataset, top_down_plane

    ds = make_dataset(tmp_path / "ds", top_down_plane(scenes=3, width=192, height=144, focal_px=185.0, seed=3))
    results = []
    for folder in scene_dirs(ds):
        scene = load_scene(folder, GraspFilter())
        assert len(scene.rects) > 0
        # every ground-truth rectangle as the top-1 prediction of its own image
        for i in range(len(scene.rects)):
            results.append(evaluate_image(f"{scene.scene_id}/{i}", scene.rects[i : i + 1], scene.rects))
    assert accuracy(results, 1) == 1.0


def test_ground_truth_maps_through_the_evaluation_score_100_percent(tmp_path):
    """Rasterised ground truth as the network's heads: image-wise and object-wise top-1 are 100 %."""
    from bingrasp.model.data import GraspFilter, SceneCache, list_scenes
    from bingrasp.model.depth_io import Normaliser
    from bingrasp.model.evaluate import evaluate_scenes
    from bingrasp.model.maps import rasterise
    from bingrasp.model.postprocess import PostprocessConfig
    from bingrasp.scene.synthetic import make_dataset, top_down_plane

    ds = make_dataset(
        tmp_path / "ds", top_down_plane(scenes=3, width=256, height=192, focal_px=300.0, camera_distance_m=(0.55, 0.55), seed=5)
    )
    infos = list_scenes(ds)
    cache = SceneCache(infos, GraspFilter())
    ids = [s.scene_id for s in infos]
    order = iter(ids * 2)

    def oracle(_x):
        scene = cache.get(next(order))
        return rasterise(scene.rects, scene.shape, scene.targets).stack(150.0)[None]

    objects = sorted({o for s in infos for o in s.objects})
    post = PostprocessConfig(jaw_ratio=0.4)
    img = evaluate_scenes(oracle, cache, ids, normaliser=Normaliser(), width_scale=150.0, post=post)
    obj = evaluate_scenes(
        oracle, cache, ids, normaliser=Normaliser(), width_scale=150.0, post=post, heldout_objects=objects, image_wise=False
    )
    assert len(img.image_wise) == 3 and accuracy(img.image_wise, 1) == 1.0
    assert len(obj.object_wise) >= 6 and accuracy(obj.object_wise, 1) == 1.0
