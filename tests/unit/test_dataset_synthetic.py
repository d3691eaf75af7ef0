"""The synthetic dataset maker writes the real layout and schema, with correct geometry."""

import json
import math

import cv2
import numpy as np
import pytest

from bingrasp.common import frames, schemas
from bingrasp.common.library import GraspLibrary, grasp_arrays
from bingrasp.dataset.reader import Dataset
from bingrasp.scene.synthetic import SyntheticConfig, make_dataset
from bingrasp.scene.synthetic_raycast import Box, cast

CFG = SyntheticConfig(scenes=4, width=128, height=96, seed=11)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("syn") / "ds", CFG)


def test_annotations_and_library_validate(root):
    ds = Dataset(root)
    scenes = list(ds.scenes())
    assert len(scenes) == CFG.scenes
    for scene in scenes:
        schemas.validate(scene.annotation, "scene_annotation", str(scene.dir))
    lib = GraspLibrary(root / "library")
    schemas.validate(lib.index, "grasp_library_index")
    for entry in lib.entries():
        obj = lib.load_object(entry.object_id)
        schemas.validate(obj, "grasp_library_object", entry.object_id)
        arrays = grasp_arrays(obj)
        assert len(arrays.grasp_ids) == entry.num_grasps > 0


def test_masks_depth_and_files_agree(root):
    for scene in Dataset(root).scenes():
        masks, depth = scene.instance_mask(), scene.depth()
        listed = {i["instance_id"] for i in scene.instances()}
        assert set(np.unique(masks)) - {0} <= listed
        for inst in scene.instances():
            assert inst["visible_pixels"] == int((masks == inst["instance_id"]).sum())
        mm = cv2.imread(str(scene.path("depth_png")), cv2.IMREAD_UNCHANGED)
        assert mm.dtype == np.uint16
        np.testing.assert_array_equal(mm, np.round(depth * 1000).astype(np.uint16))
        classes = scene.class_mask()
        names = {c["id"]: c["name"] for c in scene.annotation["classes"]}
        for inst in scene.instances("object"):
            pix = classes[masks == inst["instance_id"]]
            assert pix.size == 0 or set(np.unique(pix)) == {inst["class_id"]}
            assert names[inst["class_id"]] == inst["object_id"]


def test_occlusion_happens(root):
    fractions = [i["visible_fraction"] for s in Dataset(root).scenes() for i in s.instances("object")]
    assert min(fractions) < 0.95 and max(fractions) == 1.0


def test_grasp_rectangle_projects_grasp_origin(root):
    scene = next(Dataset(root).scenes())
    for g in scene.annotation["grasps"][:20]:
        T = np.asarray(g["T_cam_grasp"])
        uv = frames.project_points(scene.K, T[:3, 3][None])[0]
        assert g["rect"]["center_px"] == pytest.approx(uv.tolist())
        assert -math.pi / 2 < g["rect"]["angle_rad"] <= math.pi / 2
        # width in pixels ~ focal length * width / depth for a closing axis parallel to the image
        assert g["rect"]["width_px"] <= scene.K[0, 0] * g["width_m"] / T[2, 3] * 1.2 + 1e-6


def test_raycast_known_depth():
    K = np.array([[100.0, 0, 32], [0, 100.0, 24], [0, 0, 1]])
    T_world_cam = np.diag([1.0, -1.0, -1.0, 1.0])
    T_world_cam[2, 3] = 1.0  # 1 m above the origin, looking down
    box = Box(frames.make_transform(None, [0, 0, 0.05]), np.array([0.05, 0.05, 0.05]), 3)
    depth, ids, normals = cast(T_world_cam, K, 64, 48, [box], plane_half=(0.2, 1.0))
    assert ids[24, 32] == 3 and depth[24, 32] == pytest.approx(0.9, abs=1e-6)
    assert normals[24, 32] == pytest.approx([0, 0, 1])
    # the box top spans u = 32 +- 100 * 0.05 / 0.9 = 32 +- 5.56: pixel centres 26.5 ... 37.5, 12 pixels
    assert np.nonzero(ids[24] == 3)[0].tolist() == list(range(26, 38))
    assert depth[24, 32 - 12] == pytest.approx(1.0) and ids[24, 20] == 0  # u = 20.5: x = 0.115 m, on the plane
    assert depth[0, 0] == 0.0  # u = 0.5: x = 0.315 m, beyond the plane: no surface


def test_rerun_skips_and_seed_repeats(root, tmp_path):
    path = root / "scenes" / "scene_000000" / "annotation.json"
    before = path.stat().st_mtime_ns
    make_dataset(root, CFG)
    assert path.stat().st_mtime_ns == before
    other = make_dataset(tmp_path / "again", SyntheticConfig(scenes=1, width=128, height=96, seed=11))
    a = json.loads(path.read_text())
    b = json.loads((other / "scenes" / "scene_000000" / "annotation.json").read_text())
    assert a["instances"] == b["instances"] and a["grasps"] == b["grasps"]


def test_bad_config_is_named():
    with pytest.raises(ValueError, match=r"\[synthetic\] objects: low 5 is above high 2"):
        SyntheticConfig(objects=(5, 2))
