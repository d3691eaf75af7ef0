"""BOP export: gt_info recomputed from the written masks and depth matches; models in mm; poses consistent."""

import json

import cv2
import numpy as np
import pytest

from bingrasp.common import frames
from bingrasp.common import mesh_io as meshio
from bingrasp.dataset.config import ExportConfig
from bingrasp.dataset.export import export
from bingrasp.dataset.raster import bop_bbox, silhouette
from bingrasp.dataset.reader import Dataset
from bingrasp.scene.synthetic import SyntheticConfig, make_dataset

CFG = ExportConfig(format="bop", bop_images_per_scene=3)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    root = make_dataset(
        tmp_path_factory.mktemp("bop") / "ds", SyntheticConfig(scenes=4, width=128, height=96, seed=9, camera_tilt_deg=(10.0, 25.0))
    )
    out = root.parent / "bop"
    summary = export(Dataset(root), out, CFG)
    return root, out, summary


def _read(path):
    return cv2.imread(str(path), cv2.IMREAD_UNCHANGED)


def test_layout(exported):
    _, out, summary = exported
    assert summary["bop_scenes"] == 2 and summary["images"] == 4 and not summary["errors"]
    for name in ("camera.json", "models/models_info.json", "models/obj_000001.ply", "test_targets_bop19.json"):
        assert (out / name).is_file(), name
    scene = out / "train_pbr" / "000000"
    for name in (
        "scene_camera.json",
        "scene_gt.json",
        "scene_gt_info.json",
        "rgb/000000.png",
        "depth/000000.png",
        "mask/000000_000000.png",
        "mask_visib/000000_000000.png",
    ):
        assert (scene / name).is_file(), name
    assert sorted(json.loads((scene / "scene_gt.json").read_text())) == ["0", "1", "2"]


def test_gt_info_recomputed_from_written_files(exported):
    _, out, summary = exported
    checked = 0
    for folder in sorted((out / "train_pbr").iterdir()):
        cams = json.loads((folder / "scene_camera.json").read_text())
        infos = json.loads((folder / "scene_gt_info.json").read_text())
        for im_id, entries in infos.items():
            depth = _read(folder / "depth" / f"{int(im_id):06d}.png").astype(float) * cams[im_id]["depth_scale"]
            for gt_id, info in enumerate(entries):
                mask = _read(folder / "mask" / f"{int(im_id):06d}_{gt_id:06d}.png") > 0
                visib = _read(folder / "mask_visib" / f"{int(im_id):06d}_{gt_id:06d}.png") > 0
                assert not (visib & ~mask).any()
                assert info["px_count_visib"] == visib.sum()
                assert info["px_count_valid"] == (mask & (depth > 0)).sum()
                assert info["px_count_all"] >= mask.sum()
                assert info["visib_fract"] == pytest.approx(visib.sum() / info["px_count_all"])
                ys, xs = np.nonzero(visib)
                assert info["bbox_visib"] == bop_bbox(xs, ys)
                if info["px_count_all"] == mask.sum() and visib.any():  # not truncated: bbox_obj from the mask
                    ys, xs = np.nonzero(mask)
                    assert info["bbox_obj"] == bop_bbox(xs, ys)
                checked += 1
    assert checked == summary["gt"] > 0


def test_visib_fract_matches_independent_ray_cast(exported):
    """For untruncated instances the silhouette of the model equals the synthetic ray cast of the box alone."""
    root, out, _ = exported
    ds = Dataset(root)
    scenes = list(ds.scenes())
    folder = out / "train_pbr" / "000000"
    infos = json.loads((folder / "scene_gt_info.json").read_text())
    gts = json.loads((folder / "scene_gt.json").read_text())
    compared = 0
    for im_id in ("0", "1", "2"):
        scene = scenes[int(im_id)]
        by_id = {i["instance_id"]: i for i in scene.instances()}
        for gt, info in zip(gts[im_id], infos[im_id]):
            inst = by_id[gt["bingrasp_instance_id"]]
            x, y, w, h = info["bbox_obj"]
            if x > 0 and y > 0 and x + w < scene.width - 1 and y + h < scene.height - 1:
                assert info["visib_fract"] == pytest.approx(inst["visible_fraction"], abs=1e-9)
                compared += 1
    assert compared >= 5
    assert min(i["visib_fract"] for e in infos.values() for i in e) < 0.95  # occlusion is in the data


def test_models_in_millimetres_and_poses(exported):
    root, out, _ = exported
    info = json.loads((out / "models" / "models_info.json").read_text())
    ids = json.loads((out / "bingrasp_objects.json").read_text())
    sizes = {ids[k]["object_id"]: (v["size_x"], v["size_y"], v["size_z"]) for k, v in info.items()}
    assert sizes["box_small"] == pytest.approx((60, 40, 30))
    assert sizes["box_long"] == pytest.approx((140, 35, 30))  # its library mesh is written in mm
    assert info[next(k for k in ids if ids[k]["object_id"] == "box_small")]["diameter"] == pytest.approx(np.sqrt(60**2 + 40**2 + 30**2))
    scene = next(Dataset(root).scenes())
    folder = out / "train_pbr" / "000000"
    gt = json.loads((folder / "scene_gt.json").read_text())["0"]
    cam = json.loads((folder / "scene_camera.json").read_text())["0"]
    K = np.array(cam["cam_K"]).reshape(3, 3)
    T_c_w = frames.make_transform(np.array(cam["cam_R_w2c"]).reshape(3, 3), np.array(cam["cam_t_w2c"]) / 1000)
    by_id = {i["instance_id"]: i for i in scene.instances()}
    for k, g in enumerate(gt):
        model = meshio.load_mesh(out / "models" / f"obj_{g['obj_id']:06d}.ply")
        T = frames.make_transform(np.array(g["cam_R_m2c"]).reshape(3, 3), np.array(g["cam_t_m2c"]) / 1000)
        np.testing.assert_allclose(T_c_w @ np.asarray(by_id[g["bingrasp_instance_id"]]["T_world_obj"]), T, atol=1e-9)
        sil = silhouette(model.vertices / 1000, model.faces, T, K, scene.width, scene.height)
        mask = _read(folder / "mask" / f"000000_{k:06d}.png") > 0
        np.testing.assert_array_equal(sil.in_image() | (_read(folder / "mask_visib" / f"000000_{k:06d}.png") > 0), mask)


def test_depth_scale(exported):
    root, out, _ = exported
    scene = next(Dataset(root).scenes())
    png = _read(out / "train_pbr" / "000000" / "depth" / "000000.png")
    assert png.dtype == np.uint16
    np.testing.assert_allclose(png * CFG.depth_scale, scene.depth() * 1000, atol=CFG.depth_scale / 2 + 1e-3)


def test_truncated_object_counts_pixels_outside():
    square = meshio.Mesh(
        np.array([[-0.05, -0.05, 0], [0.05, -0.05, 0], [0.05, 0.05, 0], [-0.05, 0.05, 0]]), np.array([[0, 1, 2], [0, 2, 3]])
    )
    K = np.array([[100.0, 0, 32], [0, 100.0, 32], [0, 0, 1]])
    centred = silhouette(square.vertices, square.faces, frames.make_transform(None, [0, 0, 1.0]), K, 64, 64)
    shifted = silhouette(square.vertices, square.faces, frames.make_transform(None, [0.3, 0, 1.0]), K, 64, 64)  # centre at u = 62
    assert centred.canvas.sum() == shifted.canvas.sum() == 100  # 10 x 10 pixel centres inside u, v = c +- 5
    assert shifted.in_image().sum() == 70  # columns 57 ... 63 of 57 ... 66 lie in the image
    xs, ys = shifted.image_coords()
    assert xs.max() > 64  # bbox_obj reaches past the border, as BOP's does


def test_rerun_skips_unchanged_scenes(exported):
    root, out, _ = exported
    again = export(Dataset(root), out, CFG)
    assert again["skipped_bop_scenes"] == 2 and again["gt"] > 0
    ann = root / "scenes" / "scene_000003" / "annotation.json"
    doc = json.loads(ann.read_text())
    doc["render"]["note"] = "changed"
    ann.write_text(json.dumps(doc))
    assert export(Dataset(root), out, CFG)["skipped_bop_scenes"] == 1


def test_missing_library_is_a_clear_error(exported, tmp_path):
    import shutil

    from bingrasp.common.dataset_layout import DatasetError

    root, _, _ = exported
    copy_dir = tmp_path / "ds"
    shutil.copytree(root, copy_dir)
    shutil.rmtree(copy_dir / "library")
    with pytest.raises(DatasetError, match="--library"):
        export(Dataset(copy_dir), tmp_path / "bop", CFG)
