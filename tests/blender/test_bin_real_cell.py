"""Whole scenes of a real cell in Blender: table, tilted camera, distractors inside and around, annotated and exported."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from bingrasp.addon import bl_raycast  # noqa: E402
from bingrasp.addon.generator import build_scene, generate_scene, prepare_context, prepare_run  # noqa: E402
from bingrasp.common import png, schemas  # noqa: E402
from bingrasp.common.dataset_layout import load_annotation, load_depth  # noqa: E402
from bingrasp.scene import surroundings  # noqa: E402
from bingrasp.scene.config import load_config  # noqa: E402

from .fixtures import FAST, write_cube_library  # noqa: E402

CELL = FAST + [
    "distractors.inside_count=[1, 2]",
    "distractors.outside_count=[2, 3]",
    "camera.tilt_deg=[25.0, 30.0]",
    "camera.height_m=[0.6, 0.9]",
]


@pytest.fixture(scope="module")
def cube_library(tmp_path_factory):
    return write_cube_library(tmp_path_factory.mktemp("lib"))


def test_real_cell_scenes_are_annotated_with_distractors_table_and_camera(tmp_path, cube_library):
    cfg = load_config(None, CELL)
    ctx = prepare_run(cfg, cube_library, tmp_path / "ds", 2)
    assert ctx.class_names[-1] == "distractor" and ctx.distractor_class == len(ctx.class_names) - 1
    seen_outside = 0
    for index in range(2):
        generate_scene(ctx, index)
        scene = tmp_path / "ds" / "scenes" / f"scene_{index:06d}"
        doc = load_annotation(scene)
        schemas.validate(doc, schemas.SCENE_ANNOTATION, str(scene))
        cam = doc["camera"]
        assert 25.0 - 1e-6 <= np.degrees(cam["tilt_rad"]) <= 30.0 + 1e-6 and "tilt_azimuth_rad" in cam and "look_at_m" in cam
        assert doc["table"]["enabled"] and doc["table"]["height_m"] > 0.5
        items = {d["instance_id"]: d for d in doc["distractors"]["items"]}
        distractors = [i for i in doc["instances"] if i["category"] == "distractor"]
        assert {i["instance_id"] for i in distractors} == set(items) and len(distractors) >= 3
        assert all(i["class_id"] == ctx.distractor_class and i["object_id"] is None for i in distractors)
        ids = {i["instance_id"] for i in distractors}
        assert not any(g["instance_id"] in ids for g in doc["grasps"])  # no grasp labels on a distractor
        inst_mask = png.read_png(scene / "instances.png")
        class_mask = png.read_png(scene / "classes.png")
        visible = [i for i in distractors if i["visible_pixels"] > 0]
        assert visible
        for i in visible:
            assert np.all(class_mask[inst_mask == i["instance_id"]] == ctx.distractor_class)
        depth = load_depth(scene, doc)
        assert np.all(depth[inst_mask == 0] > 0)  # background is table or floor: the camera sees something everywhere
        seen_outside += sum(1 for i in distractors if items[i["instance_id"]]["placement"] == "outside")
    assert seen_outside >= 4


def test_ground_shortcut_with_a_table_equals_casting_every_pixel(cube_library):
    ctx = prepare_context(load_config(None, CELL), cube_library, 3)
    built = build_scene(ctx, 0)
    plan, rays = built.plan, built.rays
    assert plan.table is not None and rays.ground_distances is not None
    full = bl_raycast.SceneRays([(i, w, f, np.eye(4)) for i, (w, f) in rays.bodies.items()], ground_id=None)
    d1, m1 = rays.render_depth(plan.camera)
    d2, m2 = full.render_depth(plan.camera)
    assert np.array_equal(m1, m2)
    np.testing.assert_allclose(d1, d2, atol=1e-5)
    assert rays._cast_mask(plan.camera).mean() < 1.0  # the shortcut did skip pixels
    v, _ = surroundings.ground_mesh(plan.table)
    assert v[:, 2].min() == pytest.approx(-plan.table.height)


def test_coco_export_has_a_distractor_category(tmp_path, cube_library):
    pytest.importorskip("pycocotools")
    from bingrasp.dataset.config import ExportConfig
    from bingrasp.dataset.export_coco import export_coco
    from bingrasp.dataset.reader import Dataset

    cfg = load_config(None, CELL + ["render.engine='WORKBENCH'"])
    ctx = prepare_run(cfg, cube_library, tmp_path / "ds", 1)
    generate_scene(ctx, 0)
    result = export_coco(Dataset(tmp_path / "ds"), tmp_path / "coco", ExportConfig())
    import json

    doc = json.loads((tmp_path / "coco" / "annotations.json").read_text())
    cat = next(c["id"] for c in doc["categories"] if c["name"] == "distractor")
    scene_doc = load_annotation(tmp_path / "ds" / "scenes" / "scene_000000")
    visible = [i for i in scene_doc["instances"] if i["category"] == "distractor" and i["visible_pixels"] >= ExportConfig().min_visible_px]
    assert sum(1 for a in doc["annotations"] if a["category_id"] == cat) == len(visible) > 0
    assert result["errors"] == []


def test_tabletop_preset_renders_objects_on_a_tray_with_clutter_around(tmp_path, cube_library):
    cfg = load_config(None, FAST, scene_preset="tabletop")
    ctx = prepare_run(cfg, cube_library, tmp_path / "ds", 1)
    generate_scene(ctx, 0)
    scene = tmp_path / "ds" / "scenes" / "scene_000000"
    doc = load_annotation(scene)
    schemas.validate(doc, schemas.SCENE_ANNOTATION, str(scene))
    assert doc["carrier"]["carrier_type"] == "tray" and doc["carrier"]["height_m"] <= cfg.carrier.tray_height_m[1]
    assert np.degrees(doc["camera"]["tilt_rad"]) >= 15.0 - 1e-6 and doc["camera"]["fitted"] is False
    assert sum(1 for d in doc["distractors"]["items"] if d["placement"] == "outside") >= 1


def test_sensor_readings_are_written_beside_the_exact_depth(tmp_path, cube_library):
    cfg = load_config(None, FAST + ["camera.sensor_depth=['kinect_v1', 'realsense_d435']"])
    ctx = prepare_run(cfg, cube_library, tmp_path / "ds", 3)
    generate_scene(ctx, 0)
    scene = tmp_path / "ds" / "scenes" / "scene_000000"
    doc = load_annotation(scene)
    schemas.validate(doc, schemas.SCENE_ANNOTATION, str(scene))
    assert doc["files"]["sensor_depth"] == {"kinect_v1": "depth_kinect_v1.npy", "realsense_d435": "depth_realsense_d435.npy"}
    exact = load_depth(scene, doc)
    for name in ("kinect_v1", "realsense_d435"):
        reading = load_depth(scene, doc, sensor=name)
        assert reading.shape == exact.shape and reading.dtype == np.float32
        valid = (reading > 0) & (exact > 0)
        assert 0.5 < valid.mean() < 1.0  # holes where the sensor reads nothing, most pixels read
        assert 0 < np.median(np.abs(reading[valid] - exact[valid])) < 0.02  # noisy, yet the same scene
    with pytest.raises(Exception, match="no reading of sensor 'kinect_azure_nfov'"):
        load_depth(scene, doc, sensor="kinect_azure_nfov")
