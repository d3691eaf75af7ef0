"""Synthetic dataset, reader, filters, splits, augmentation and depth files (model/, numpy + OpenCV)."""

import json

import numpy as np
import pytest

from bingrasp.common.dataset_layout import load_annotation, scene_dirs
from bingrasp.common.rects import angle_difference
from bingrasp.common.schemas import validate
from bingrasp.model.augment import AugmentConfig, _cv_matrix, make_sample, view_matrix, warp_rects
from bingrasp.model.data import GraspFilter, SceneCache, list_scenes, load_scene
from bingrasp.model.depth_io import DepthError, Normaliser, fill_holes, read_depth, write_depth_png
from bingrasp.model.splits import make_split, read_split, write_split
from bingrasp.scene.synthetic import make_dataset, top_down_plane


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return make_dataset(
        tmp_path_factory.mktemp("synth") / "ds",
        top_down_plane(scenes=5, width=192, height=144, focal_px=185.0, camera_distance_m=(0.6, 0.6), seed=11),
    )


def test_synthetic_scenes_follow_the_schema_and_layout(dataset):
    folders = scene_dirs(dataset)
    assert len(folders) == 5
    for folder in folders:
        doc = load_annotation(folder)
        validate(doc, "scene_annotation", source=str(folder))
        for key in ("depth", "depth_png", "instance_mask", "class_mask", "rgb"):
            assert (folder / doc["files"][key]).is_file()
    assert json.loads((dataset / "dataset.json").read_text())["seed"] == 11


def test_synthetic_rects_sit_on_their_objects(dataset):
    import cv2

    for folder in scene_dirs(dataset):
        doc = load_annotation(folder)
        inst = cv2.imread(str(folder / "instances.png"), cv2.IMREAD_UNCHANGED)
        for g in doc["grasps"]:
            if g["reason"] == "out_of_view":
                continue
            u, v = g["rect"]["center_px"]
            assert inst[int(v), int(u)] == g["instance_id"]  # the grasp centre sees its own object


def test_rerun_keeps_complete_scenes(dataset):
    folder = scene_dirs(dataset)[0]
    before = (folder / "annotation.json").stat().st_mtime_ns
    make_dataset(dataset, top_down_plane(scenes=5, width=192, height=144, focal_px=185.0, camera_distance_m=(0.6, 0.6), seed=11))
    assert (folder / "annotation.json").stat().st_mtime_ns == before


def test_reader_filters(dataset):
    folder = scene_dirs(dataset)[0]
    doc = load_annotation(folder)
    reachable = [g for g in doc["grasps"] if g["reachable"]]
    assert len(load_scene(folder, GraspFilter()).rects) == len(reachable)
    assert len(load_scene(folder, GraspFilter(reachable_only=False)).rects) == sum(
        1 for g in doc["grasps"] if 0 <= g["rect"]["center_px"][0] < 192 and 0 <= g["rect"]["center_px"][1] < 144
    )
    good = load_scene(folder, GraspFilter(min_quality=0.6))
    assert len(good.rects) == sum(1 for g in reachable if g["quality"] >= 0.6)
    oid = reachable[0]["object_id"]
    only = load_scene(folder, GraspFilter(objects=(oid,)))
    assert set(only.object_ids) == {oid}
    assert oid not in set(load_scene(folder, GraspFilter(exclude_objects=(oid,))).object_ids)
    rates = load_scene(folder, GraspFilter(quality_target="success_rate")).targets
    np.testing.assert_allclose(rates, [g["success_rate"] for g in reachable])
    assert np.all(load_scene(folder, GraspFilter()).targets == 1.0)


def test_reader_scene_filter_and_bad_scene(dataset, tmp_path):
    infos = list_scenes(dataset, scenes=("scene_000001", "scene_000003"))
    assert [s.scene_id for s in infos] == ["scene_000001", "scene_000003"]
    with pytest.raises(ValueError, match="scene_999999"):
        list_scenes(dataset, scenes=("scene_999999",))
    with pytest.raises(ValueError, match="not a bingrasp dataset"):
        list_scenes(tmp_path)


def test_bad_filter_value():
    with pytest.raises(ValueError, match="quality_target"):
        GraspFilter(quality_target="best")
    with pytest.raises(ValueError, match="positives"):
        GraspFilter(positives="in_view")


def _grasp(reachable, reason, tilt_deg):
    t = np.radians(tilt_deg)
    T = [[1, 0, 0, 0], [0, np.cos(t), -np.sin(t), 0], [0, np.sin(t), np.cos(t), 1.0], [0, 0, 0, 1]]
    return {"reachable": reachable, "reason": reason, "T_cam_grasp": T, "quality": 0.9}


def test_top_down_positives_keep_wall_blocked_and_out_of_cone_grasps_near_the_optical_axis():
    top = GraspFilter(positives="top_down", max_approach_deg=45.0)
    assert top.keep(_grasp(True, None, 60.0), "a")  # reachable always counts
    assert top.keep(_grasp(False, "blocked_by_wall", 30.0), "a")
    assert top.keep(_grasp(False, "approach_outside_cone", 44.0), "a")
    assert not top.keep(_grasp(False, "approach_outside_cone", 46.0), "a")
    assert not top.keep(_grasp(False, "blocked_by_wall", 120.0), "a")  # from below
    for reason in ("blocked_by_object", "blocked_by_floor", "target_covered"):
        assert not top.keep(_grasp(False, reason, 0.0), "a")
    assert not GraspFilter().keep(_grasp(False, "blocked_by_wall", 0.0), "a")  # default: reachable only
    assert GraspFilter(positives="all").keep(_grasp(False, "blocked_by_object", 170.0), "a")
    assert not GraspFilter(positives="top_down", exclude_objects=("a",)).keep(_grasp(False, "blocked_by_wall", 0.0), "a")


def test_split_is_fixed_by_seed_and_disjoint(dataset, tmp_path):
    infos = list_scenes(dataset)
    a = make_split(infos, 0.4, 0.3, seed=5)
    assert a == make_split(infos, 0.4, 0.3, seed=5)
    assert set(a["train_scenes"]).isdisjoint(a["val_scenes"]) and len(a["val_scenes"]) == 2
    assert set(a["train_objects"]).isdisjoint(a["heldout_objects"]) and len(a["heldout_objects"]) >= 1
    assert set(a["train_scenes"]) | set(a["val_scenes"]) == {s.scene_id for s in infos}
    seeds = {tuple(make_split(infos, 0.4, 0.3, seed=s)["val_scenes"]) for s in range(8)}
    assert len(seeds) > 1
    write_split(tmp_path, a)
    assert read_split(tmp_path) == a


def test_augmentation_is_seeded(dataset):
    scene = load_scene(scene_dirs(dataset)[0])
    cfg = AugmentConfig(crop_size=96)
    norm = Normaliser()
    s1 = make_sample(scene, np.random.default_rng(3), cfg, norm, 150.0)
    s2 = make_sample(scene, np.random.default_rng(3), cfg, norm, 150.0)
    s3 = make_sample(scene, np.random.default_rng(4), cfg, norm, 150.0)
    np.testing.assert_array_equal(s1.x, s2.x)
    np.testing.assert_array_equal(s1.y, s2.y)
    assert not np.array_equal(s1.x, s3.x)
    assert s1.x.shape == (96, 96) and s1.y.shape == (4, 96, 96)


def test_validation_sample_is_a_plain_crop(dataset):
    scene = load_scene(scene_dirs(dataset)[1])
    cfg = AugmentConfig(crop_size=96)
    A = view_matrix(np.random.default_rng(0), scene, cfg, augment=False)
    assert np.allclose(A[:, :2], np.eye(2))  # no rotation, no zoom
    s = make_sample(scene, np.random.default_rng(0), cfg, Normaliser(), 150.0, augment=False)
    du, dv = A[:, 2]
    r0, c0 = int(round(-dv)), int(round(-du))
    expected = Normaliser().apply(fill_holes(scene.depth), Normaliser().params(scene.depth))[r0 : r0 + 96, c0 : c0 + 96]
    np.testing.assert_allclose(s.x, expected, atol=1e-5)  # exactly the crop, no noise


def test_warped_rects_follow_the_warped_image(dataset):
    """A marked grasp centre and finger moved by OpenCV land where warp_rects puts them."""
    import cv2

    r = np.array([[100.5, 70.5, 0.4, 30.0, 10.0]])
    t, zoom = 1.0, 1.15
    L = zoom * np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    A = np.hstack([L, (np.array([48.0, 48.0]) - L @ r[0, :2])[:, None]])  # the grasp centre goes to (48, 48)
    found = []
    for t_finger in (0.0, 1.0):
        img = np.zeros((144, 192), np.float32)
        u, v = r[0, 0] + t_finger * 15 * np.cos(0.4), r[0, 1] + t_finger * 15 * np.sin(0.4)
        img[int(v), int(u)] = 1.0
        warped = cv2.warpAffine(img, _cv_matrix(A), (96, 96), flags=cv2.INTER_LINEAR)
        found.append(np.unravel_index(np.argmax(warped), warped.shape))
    centre, finger = found
    w = warp_rects(r, A)[0]
    assert np.hypot(centre[1] + 0.5 - w[0], centre[0] + 0.5 - w[1]) < 1.5
    direction = np.arctan2(finger[0] - centre[0], finger[1] - centre[1])
    assert angle_difference(direction, w[2]) < 0.15
    assert w[0] == pytest.approx(48.0) and w[1] == pytest.approx(48.0)
    assert angle_difference(w[2], 0.4 + t) < 1e-9
    assert w[3] == pytest.approx(30.0 * zoom) and w[4] == pytest.approx(10.0 * zoom)


def test_heldout_objects_leave_the_loss(dataset):
    scene = load_scene(scene_dirs(dataset)[0])
    held = scene.instance_ids[0]
    cfg = AugmentConfig(crop_size=96, heldout_margin_px=0, focus_grasps=1.0)
    s = make_sample(scene, np.random.default_rng(0), cfg, Normaliser(), 150.0, heldout_instances=[held], augment=False)
    A = view_matrix(np.random.default_rng(0), scene, cfg, augment=False)
    vv, uu = np.mgrid[0:96, 0:96]
    src_u, src_v = (uu + 0.5 - A[0, 2]).astype(int), (vv + 0.5 - A[1, 2]).astype(int)
    ok = (src_u >= 0) & (src_u < scene.shape[1]) & (src_v >= 0) & (src_v < scene.shape[0])
    inst = np.zeros((96, 96), int)
    inst[ok] = scene.instance_mask[src_v[ok], src_u[ok]]
    assert (s.weight[inst == held] == 0).all()
    assert (s.weight[(inst != held) & ok] == 1).all()


def test_sensor_effects_make_holes_and_noise(dataset):
    scene = load_scene(scene_dirs(dataset)[0])
    from bingrasp.model.augment import sensor_effects

    cfg = AugmentConfig(crop_size=96, holes_max=6, edge_dropout=1.0)
    d = sensor_effects(np.random.default_rng(1), scene.depth, cfg)
    assert (d == 0).sum() > 0
    valid = d > 0
    noise = d[valid] - scene.depth[valid]
    assert 0.0005 < noise.std() < 0.005


def test_normalisation_modes():
    d = np.array([[0.5, 0.7], [0.9, 0.0]], np.float32)
    x = Normaliser("minmax")(d)
    assert x[0, 0] == pytest.approx(-1.0) and x[1, 0] == pytest.approx(1.0)
    assert Normaliser("mean")(d)[0, 1] == pytest.approx(0.0, abs=1e-6)
    assert Normaliser("metric", 0.5)(d)[1, 0] == pytest.approx(0.4)
    # median: metres from the median valid depth (0.7) over 0.1 m, clipped to +-1.5
    m = Normaliser("median")(d)
    assert m[0, 1] == pytest.approx(0.0, abs=1e-5) and m[1, 0] == pytest.approx(1.5) and m[0, 0] == pytest.approx(-1.5)
    near = Normaliser("median")(np.array([[0.8, 0.9, 0.9]], np.float32))
    far = Normaliser("median")(np.array([[1.3, 1.4, 1.4]], np.float32))  # same heights, camera 0.5 m higher
    np.testing.assert_allclose(near, far, atol=1e-5)
    np.testing.assert_allclose(near, [[-1.0, 0.0, 0.0]], atol=1e-5)
    with pytest.raises(ValueError, match="normalisation"):
        Normaliser("zscore")


def test_depth_files_round_trip(tmp_path):
    import cv2

    rng = np.random.default_rng(0)
    depth = rng.uniform(0.4, 1.2, (24, 32)).astype(np.float32)
    depth[3, 4] = 0
    np.save(tmp_path / "d.npy", depth)
    np.testing.assert_array_equal(read_depth(tmp_path / "d.npy"), depth)
    write_depth_png(tmp_path / "d.png", depth)
    np.testing.assert_allclose(read_depth(tmp_path / "d.png"), np.round(depth * 1000) / 1000, atol=1e-6)
    assert cv2.imwrite(str(tmp_path / "d.tiff"), depth)
    np.testing.assert_array_equal(read_depth(tmp_path / "d.tiff"), depth)
    read_depth(tmp_path / "d.npy")  # sets OPENCV_IO_ENABLE_OPENEXR before any EXR is touched
    from bingrasp.model.depth_io import _cv2

    if _cv2().imwrite(str(tmp_path / "d.exr"), depth):
        np.testing.assert_array_equal(read_depth(tmp_path / "d.exr"), depth)
    nan = depth.copy()
    nan[0, 0] = np.nan
    np.save(tmp_path / "n.npy", nan)
    assert read_depth(tmp_path / "n.npy")[0, 0] == 0
    cv2.imwrite(str(tmp_path / "c.png"), np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(DepthError, match="colour"):
        read_depth(tmp_path / "c.png")
    with pytest.raises(DepthError, match="unknown depth format"):
        read_depth(tmp_path / "d.jpg")


def test_fill_holes_interpolates():
    d = np.full((20, 20), 0.8, np.float32)
    d[5:8, 5:8] = 0
    f = fill_holes(d)
    assert np.allclose(f, 0.8, atol=1e-4)


def test_scene_cache_bounds_memory(dataset):
    infos = list_scenes(dataset)
    cache = SceneCache(infos, GraspFilter(), capacity=2)
    for s in infos:
        cache.get(s.scene_id)
    assert len(cache._scenes) == 2


def test_numpy_modules_do_not_import_torch():
    import subprocess
    import sys

    code = (
        "import sys\nimport bingrasp.model.evaluate, bingrasp.model.metric, bingrasp.model.postprocess, bingrasp.model.maps, "
        "bingrasp.model.augment, bingrasp.model.config, bingrasp.scene.synthetic, bingrasp.model.splits, bingrasp.model.cli\n"
        "assert 'torch' not in sys.modules, 'torch was imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_a_broken_scene_is_skipped_by_the_reader(dataset, tmp_path):
    import shutil

    copy = tmp_path / "ds"
    shutil.copytree(dataset, copy)
    (copy / "scenes" / "scene_000002" / "annotation.json").write_text("{not json")
    ids = [s.scene_id for s in list_scenes(copy)]
    assert "scene_000002" not in ids and len(ids) == 4
    (copy / "scenes" / "scene_000003" / "depth.npy").unlink()
    with pytest.raises(ValueError, match="depth.npy"):
        load_scene(copy / "scenes" / "scene_000003")


def test_input_scale_shrinks_every_crop_and_its_rectangles(dataset):
    scene = load_scene(scene_dirs(dataset)[1])
    half = AugmentConfig(crop_size=96, input_scale=0.5)
    A = view_matrix(np.random.default_rng(0), scene, half, augment=False)
    assert np.allclose(A[:, :2], 0.5 * np.eye(2))  # a validation crop covers 192 source pixels
    for seed in range(5):
        L = view_matrix(np.random.default_rng(seed), scene, half, augment=True)[:, :2]
        zoom = np.sqrt(abs(np.linalg.det(L)))
        assert 0.5 * half.zoom_min - 1e-9 <= zoom <= 0.5 * half.zoom_max + 1e-9
    rects = warp_rects(scene.rects[:1], A)
    assert rects[0, 3] == pytest.approx(0.5 * scene.rects[0, 3]) and rects[0, 4] == pytest.approx(0.5 * scene.rects[0, 4])
    with pytest.raises(ValueError, match="input_scale"):
        AugmentConfig(input_scale=0.0)
