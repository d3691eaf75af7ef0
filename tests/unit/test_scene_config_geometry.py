"""Pure parts of bin composition: carrier geometry, sampling, rules, rectangles, PNG, built-in library, store."""

import json
import os

import numpy as np
import pytest

from bingrasp.common import frames, png, rects, schemas
from bingrasp.common.library import GraspLibrary
from bingrasp.headless.cli import shard_indices
from bingrasp.scene import builtin_library, carrier_geometry, shapes
from bingrasp.scene.config import load_config
from bingrasp.scene.dataset_writer import DatasetStore, DatasetStoreError, encode_depth_mm
from bingrasp.scene.library import load_scene_objects
from bingrasp.scene.plan import InstanceSpec
from bingrasp.scene.reachability import approach_angle, in_view
from bingrasp.scene.rules import check_rules
from bingrasp.scene.sampling import camera_pose, sample_plan

SPEC = carrier_geometry.CarrierSpec("procedural", 0.4, 0.3, 0.2, 0.004, 0.005, np.radians(2.0), 0.01, 0.008, (0.1, 0.2, 0.5), 0.4)


def test_carrier_mesh_is_closed_and_its_inner_wall_matches_inner_half():
    v, f = carrier_geometry.carrier_mesh(SPEC)
    assert shapes.signed_volume(v, f) > 0
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)  # closed: every edge shared by two triangles
    inner_top = v[16:20]  # ring 4 of the profile: inner top edge
    np.testing.assert_allclose(np.abs(inner_top[:, :2]), np.tile(SPEC.inner_half(SPEC.rim_z), (4, 1)), atol=1e-12)
    assert np.abs(v[:, 0]).max() == pytest.approx(0.2) and np.abs(v[:, 1]).max() == pytest.approx(0.15)
    assert SPEC.inner_half(SPEC.floor)[0] < SPEC.inner_half(SPEC.rim_z)[0]  # draft: wider at the top


def test_collision_boxes_leave_the_inner_volume_free_and_close_it():
    boxes = carrier_geometry.collision_boxes(SPEC, 0.03)

    def inside_any(p):
        for size, T in boxes:
            local = frames.transform_points(frames.invert(T), p[None])[0]
            if np.all(np.abs(local) <= size / 2 + 1e-12):
                return True
        return False

    for z in (SPEC.floor + 0.01, 0.1, SPEC.rim_z - 0.005):
        hx, hy = SPEC.inner_half(z)
        assert not inside_any(np.array([hx - 0.001, 0.0, z])) and inside_any(np.array([hx + 0.001, 0.0, z]))
        assert not inside_any(np.array([0.0, -hy + 0.001, z])) and inside_any(np.array([0.0, -hy - 0.001, z]))
    assert not inside_any(np.array([0.0, 0.0, SPEC.floor + 0.001])) and inside_any(np.array([0.0, 0.0, SPEC.floor - 0.001]))


def test_inside_violation_and_rules():
    cube_v, cube_f = shapes.box((0.04, 0.04, 0.04))

    def cube_at(iid, x, z):
        return InstanceSpec(iid, "object", "cube", "cube", 3, cube_v, cube_f, frames.make_transform(None, (x, 0.0, z)))

    cfg = load_config().objects
    ok = cube_at(2, 0.0, SPEC.floor + 0.02)
    assert check_rules(SPEC, [ok], cfg) == []
    out = cube_at(3, SPEC.inner_half(0.1)[0] + 0.01, 0.1)  # 3 cm past the wall
    high = cube_at(4, 0.0, SPEC.rim_z + 0.01)
    broken = check_rules(SPEC, [ok, out, high], cfg, penetration=lambda a, b: 0.0)
    assert any("instance 3" in b and "outside" in b for b in broken)
    assert any("instance 4" in b and "above the rim" in b for b in broken)
    deep = check_rules(SPEC, [ok, cube_at(5, 0.01, SPEC.floor + 0.02)], cfg, penetration=lambda a, b: 0.01)
    assert deep == ["instances 2 and 5 interpenetrate by 10.0 mm"]


def test_sampling_is_reproducible_and_keeps_its_promises(tmp_path):
    lib = builtin_library.ensure_builtin_library(tmp_path / "lib")
    objects, names = load_scene_objects(GraspLibrary(lib))
    cfg = load_config(None, ["camera.fit_probability=1.0"])  # every camera fitted: the whole carrier in view
    a = sample_plan(cfg, objects, np.random.default_rng(7))
    b = sample_plan(cfg, objects, np.random.default_rng(7))
    assert [i.kind for i in a.instances] == [i.kind for i in b.instances]
    np.testing.assert_array_equal(a.camera.T_world_cam, b.camera.T_world_cam)
    n_obj = sum(1 for i in a.instances if i.category == "object")
    assert cfg.objects.total_count[0] <= n_obj <= cfg.objects.total_count[1]
    assert [i.instance_id for i in a.all_instances()] == list(range(1, len(a.all_instances()) + 1))
    centres = np.array([i.T_world_obj[:3, 3] for i in a.instances])
    radii = np.array([i.radius for i in a.instances])
    assert np.all(centres[:, 2] - radii > a.carrier.rim_z)  # released above the rim
    d = np.linalg.norm(centres[:, None] - centres[None], axis=2) + np.eye(len(centres)) * 1e9
    assert np.all(d >= radii[:, None] + radii[None] - 1e-9)  # and not overlapping
    K, intr = a.camera.K, a.camera.intrinsics
    corners = np.array([[sx * a.carrier.length / 2, sy * a.carrier.width / 2, a.carrier.rim_z] for sx in (-1, 1) for sy in (-1, 1)])
    assert np.all(in_view(K, intr.width, intr.height, a.camera.T_world_cam, corners))  # the whole carrier is in view
    assert names[:3] == ["background", "carrier", "packaging"]


def test_camera_pose_looks_straight_down_with_image_x_along_world_x():
    T = camera_pose(np.zeros(3), 1.0, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(T[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], [0, 0, 1.0])
    uv = frames.project_points(
        np.array([[100.0, 0, 50], [0, 100.0, 40], [0, 0, 1]]), frames.transform_points(frames.invert(T), [[0.1, 0.2, 0.0]])
    )
    np.testing.assert_allclose(uv, [[60.0, 20.0]])  # +x right, +y up in the image (v decreases)


def test_grasp_rectangle_centre_angle_and_widths():
    K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])

    def grasp(closing, origin):
        y = np.asarray(closing, float) / np.linalg.norm(closing)
        z = np.array([0.0, 0.0, 1.0])
        return frames.make_transform(np.column_stack([np.cross(y, z), y, z]), origin)

    T = np.array(
        [
            grasp([1, 0, 0], [0, 0, 0.5]),
            grasp([0, 1, 0], [0.1, 0, 0.5]),
            grasp([1, 1, 0], [0, 0, 1.0]),
            grasp([1, -1, 0], [0, 0, 1.0]),
            grasp([-1, 0, 0], [0, 0, 0.5]),
        ]
    )
    r = rects.project_grasps(K, T, np.full(5, 0.04), 0.02)
    np.testing.assert_allclose(r["center_px"][:2], [[320, 240], [420, 240]])
    np.testing.assert_allclose(r["angle_rad"], [0.0, np.pi / 2, np.pi / 4, -np.pi / 4, 0.0], atol=1e-12)  # -x wraps to 0
    np.testing.assert_allclose(r["width_px"][[0, 2]], [40.0, 20.0])
    np.testing.assert_allclose(r["jaw_px"][0], 20.0)
    assert rects.wrap_half_pi(-np.pi / 2) == pytest.approx(np.pi / 2)


def test_approach_angle_of_top_and_side_grasps():
    down = frames.make_transform(np.diag([1.0, -1.0, -1.0]))
    side = frames.make_transform(np.array([[0, 0, 1.0], [0, 1.0, 0], [-1.0, 0, 0]]))
    np.testing.assert_allclose(approach_angle(np.array([down, side])), [0.0, np.pi / 2])


def test_png_round_trip_16_bit_and_rgb():
    rng = np.random.default_rng(0)
    mask = rng.integers(0, 65535, size=(37, 53), dtype=np.uint16)
    np.testing.assert_array_equal(png.decode_png(png.encode_png(mask)), mask)
    rgb = rng.integers(0, 255, size=(9, 11, 3), dtype=np.uint8)
    np.testing.assert_array_equal(png.decode_png(png.encode_png(rgb)), rgb)
    np.testing.assert_array_equal(encode_depth_mm(np.array([0.0, 0.8004, 70.0]), 0.001), [0, 800, 65535])


def test_builtin_library_is_schema_valid_and_its_grasps_touch_the_surface(tmp_path):
    root = builtin_library.ensure_builtin_library(tmp_path)
    index = json.loads((root / "index.json").read_text())
    schemas.validate(index, schemas.GRASP_LIBRARY_INDEX, "index")
    lib = GraspLibrary(root)
    for entry in lib.entries():
        doc = lib.load_object(entry.object_id)
        schemas.validate(doc, schemas.GRASP_LIBRARY_OBJECT, entry.object_id)
        assert doc["generator"]["simulated"] is False and all(g["stats"]["n_trials"] == 0 for g in doc["grasps"])
        ext = np.array(doc["mesh"]["extents_m"]) / 2
        for g in doc["grasps"]:
            T = np.array(g["T_obj_grasp"])
            assert np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3)) and np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
            a, b = (np.array(c["point"]) for c in g["contacts"])
            assert np.linalg.norm(a - b) == pytest.approx(g["width_m"]) and g["width_m"] <= builtin_library.STROKE_M
            if entry.object_id.startswith(("cube", "box", "bar")):
                assert np.isclose(np.abs(a), ext).any() and np.isclose(np.abs(b), ext).any()  # on a face
    mtime = (root / "index.json").stat().st_mtime_ns
    builtin_library.ensure_builtin_library(tmp_path)
    assert (root / "index.json").stat().st_mtime_ns == mtime  # complete: not rewritten


def test_store_commits_atomically_cleans_leftovers_and_refuses_another_run(tmp_path):
    store = DatasetStore(tmp_path)
    store.open_run({"seed": 1}, "[render]\n")
    stale = store.scenes / ".tmp-scene_000000-999999999"  # a dead process's leftovers
    stale.mkdir()
    half = store.scene_dir(0)
    half.mkdir()
    (half / "depth.npy").write_bytes(b"x")  # a scene folder without annotation is not a scene
    tmp = store.begin_scene(0)
    assert not stale.exists() and not half.exists() and tmp.name == f".tmp-scene_000000-{os.getpid()}"
    assert not store.is_complete(0)
    store.write_arrays(tmp, np.full((4, 5), 0.5), np.ones((4, 5)), np.full((4, 5), 3), 0.001)
    doc = {"scene_id": "scene_000000", "scene_index": 0, "camera": {}, "instances": [], "grasps": []}
    store.commit_scene(tmp, 0, doc)
    assert store.is_complete(0) and not tmp.exists()
    assert png.read_png(store.scene_dir(0) / "depth_mm.png")[0, 0] == 500
    (store.root / "index.sqlite").unlink()
    assert store.sync_index() == 1 and store.sync_index() == 0
    with pytest.raises(DatasetStoreError, match="another seed"):
        DatasetStore(tmp_path).open_run({"seed": 2}, "[render]\n")


def test_shards_partition_the_scenes():
    parts = [shard_indices(10, (i, 3)) for i in range(3)]
    assert sorted(sum(parts, [])) == list(range(10)) and parts[1] == [1, 4, 7]
