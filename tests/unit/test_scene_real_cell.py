"""Scenes as real cells show them (no bpy): tilted cameras, tables, real carriers, distractors placed by the rules.

Known answers at a 30 deg tilt: the camera pose, the 2-D grasp rectangles and the reachability
verdict; placement rules over many seeds; the analytic ground against a brute-force ray cast.
"""

import numpy as np
import pytest

from bingrasp.common.config_fields import ConfigError
from bingrasp.common.rects import project_grasps as grasp_rectangles
from bingrasp.model.data import GraspFilter
from bingrasp.scene import reachability, sampling, shapes, spawn, surroundings
from bingrasp.scene.carrier_geometry import CarrierSpec, inside_violation
from bingrasp.scene.config import CARRIER_COLORS, ReachabilityConfig, config_from_dict, load_config
from bingrasp.scene.library import SceneObject
from bingrasp.scene.plan import CameraSpec
from bingrasp.scene.rules import check_rules
from bingrasp.scene.sampling import camera_pose
from bingrasp.scene.sensors import Intrinsics

INTR = Intrinsics(500.0, 500.0, 320.0, 240.0, 640, 480)


def _objects():
    box = shapes.box((0.05, 0.04, 0.03))
    cyl = shapes.cylinder(0.02, 0.06)
    return [SceneObject("box", "box", 3, *box, None, "", {}), SceneObject("cyl", "cyl", 4, *cyl, None, "", {})]


def _plans(preset=None, n=60, overrides=()):
    cfg = load_config(None, list(overrides), scene_preset=preset)
    out = []
    for i in range(n):
        rng = np.random.default_rng(1000 + i)
        plan = sampling.sample_plan(cfg, _objects(), rng)
        spawn.pack_release_poses(plan.instances, plan.carrier, rng)
        out.append(plan)
    return cfg, out


def test_defaults_are_a_real_cell_and_topdown_turns_it_off():
    cfg = load_config()
    assert cfg.camera.tilt_deg[1] >= 30 and cfg.camera.height_m == (0.5, 1.5) and cfg.camera.fit_probability < 1
    assert cfg.carrier.height_m == (0.12, 0.32) and {(0.3, 0.2), (0.4, 0.3), (0.6, 0.4)} <= set(cfg.carrier.footprints_m)
    assert len(CARRIER_COLORS) >= 6 and cfg.table.enabled and cfg.distractors.enabled
    shallow = load_config(scene_preset="shallow")
    assert shallow.camera.tilt_deg[1] >= 30 and shallow.table.enabled and shallow.distractors.enabled  # the demo sees the variety
    top = load_config(scene_preset="topdown")
    assert top.camera.tilt_deg == (0.0, 6.0) and not top.table.enabled and not top.distractors.enabled


@pytest.mark.parametrize(
    "tables, needle",
    [
        ({"distractors": {"source": "mesh_folder"}}, "[distractors] mesh_folder"),
        ({"table": {"size_m": [[0.2, 0.2]]}}, "[table] size_m"),
        ({"camera": {"fit_probability": 1.5}}, "fit_probability"),
        ({"distractors": {"inside_shapes": ["cube"]}}, "'cube' is not one of"),
        ({"carrier": {"tray_height_m": [0.008, 0.01], "floor_thickness_m": [0.003, 0.006]}}, "[carrier] tray_height_m"),
    ],
)
def test_bad_values_name_the_key(tables, needle):
    with pytest.raises(ConfigError) as err:
        config_from_dict(tables, "cell.toml")
    assert needle in str(err.value)


def test_camera_pose_at_30_deg_looks_at_the_target_from_the_height():
    target = np.array([0.05, -0.03, 0.01])
    T = camera_pose(target, 0.9, np.radians(30), np.radians(70), 0.0)
    axis = T[:3, 2]
    assert np.degrees(np.arccos(-axis[2])) == pytest.approx(30.0, abs=1e-9)
    assert T[2, 3] - target[2] == pytest.approx(0.9)  # height is vertical
    offset = T[:3, 3] - target
    assert np.degrees(np.arctan2(offset[1], offset[0])) == pytest.approx(70.0)  # the camera sits towards the azimuth
    assert np.linalg.norm(np.cross(axis, target - T[:3, 3])) == pytest.approx(0.0, abs=1e-12)  # the target is on the optical axis


def test_grasp_rectangles_known_answer_at_30_deg_tilt():
    """Camera 1 m above the target, tilted 30 deg towards +y: a 6 cm grasp at the target closing along world x
    projects to the principal point with width f * w / d (d = 1 / cos 30 m) and angle 0; closing along world y
    (in the tilt plane) it points along the image v axis."""
    T_world_cam = camera_pose(np.zeros(3), 1.0, np.radians(30), np.radians(90), 0.0)
    T_cam_world = np.linalg.inv(T_world_cam)
    d = 1.0 / np.cos(np.radians(30))

    def top_down(closing, origin=(0.0, 0.0, 0.0)):
        z = np.array([0.0, 0.0, -1.0])
        y = np.asarray(closing, float)
        T = np.eye(4)
        T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = np.cross(y, z), y, z, origin
        return T_cam_world @ T

    rect = grasp_rectangles(INTR.K, np.stack([top_down([1, 0, 0]), top_down([0, 1, 0])]), [0.06, 0.06], 0.02)
    np.testing.assert_allclose(rect["center_px"], [[320.0, 240.0], [320.0, 240.0]], atol=1e-9)
    assert rect["width_px"][0] == pytest.approx(500.0 * 0.06 / d, rel=1e-9)
    assert rect["jaw_px"][0] == pytest.approx(500.0 * 0.02 / d, rel=1e-9)
    assert abs(rect["angle_rad"][0]) < 1e-9 or abs(abs(rect["angle_rad"][0]) - np.pi) < 1e-9
    assert abs(rect["angle_rad"][1]) == pytest.approx(np.pi / 2, abs=1e-9)
    # the projected pads of the x-closing grasp lie w * f / (2 d) either side of the centre
    pads = np.array([[-0.03, 0, 0, 1], [0.03, 0, 0, 1]]) @ T_cam_world.T
    uv = (pads[:, :3] @ INTR.K.T)[:, :2] / pads[:, 2:3]
    assert np.linalg.norm(uv[1] - uv[0]) == pytest.approx(rect["width_px"][0], rel=1e-9)
    # off the axis, 10 cm towards the camera's side: the centre is where K projects the point
    off = top_down([1, 0, 0], (0.0, 0.1, 0.0))
    p = off[:3, 3]
    r = grasp_rectangles(INTR.K, off[None], [0.06], 0.02)
    np.testing.assert_allclose(r["center_px"][0], [500.0 * p[0] / p[2] + 320.0, 500.0 * p[1] / p[2] + 240.0], atol=1e-9)
    assert r["width_px"][0] == pytest.approx(500.0 * 0.06 / p[2], rel=1e-9)


def _no_hits(origins, dirs, lengths, skip):
    n = len(origins)
    return reachability.Hits(np.full(n, reachability.NO_HIT), np.full(n, np.inf), np.zeros((n, 3)), np.zeros((n, 3)))


def test_reachability_and_top_down_labels_with_a_30_deg_camera():
    """Approach cone is about world vertical, the view about the camera: at 30 deg tilt a vertical grasp in view is
    reachable and a 'top_down' positive (30 deg off the optical axis); one along the optical axis of a 50 deg camera is not reachable."""
    cfg = ReachabilityConfig()
    gripper = reachability.Gripper.from_config(cfg)
    classifier = reachability.HitClassifier({5: "object"}, 0.0, 1)
    T_grasp = np.eye(4)
    T_grasp[:3, :3] = np.diag([1.0, -1.0, -1.0])  # approach straight down
    for tilt_deg, approach, expected in ((30, None, None), (50, "optical", "approach_outside_cone")):
        T_world_cam = camera_pose(np.zeros(3), 0.8, np.radians(tilt_deg), 0.4, 0.0)
        cam = CameraSpec(INTR, T_world_cam, None, 0.05, 10.0, np.radians(tilt_deg))
        T = T_grasp.copy()
        if approach == "optical":
            T[:3, :3] = T_world_cam[:3, :3]
        verdict = reachability.classify_grasps(T[None], [0.04], [5], {5}, _no_hits, classifier, gripper, cfg, cam)
        assert verdict.reason[0] == expected
    T_world_cam = camera_pose(np.zeros(3), 0.8, np.radians(30), 0.4, 0.0)
    T_cam_grasp = np.linalg.inv(T_world_cam) @ T_grasp
    assert T_cam_grasp[2, 2] == pytest.approx(np.cos(np.radians(30)))
    label = {"reachable": True, "reason": None, "T_cam_grasp": T_cam_grasp.tolist(), "quality": 1.0}
    assert GraspFilter(positives="top_down").keep(label, "box")
    assert not GraspFilter(positives="top_down", max_approach_deg=25.0).keep(dict(label, reachable=False, reason="blocked_by_wall"), "box")


def test_sampled_cameras_cover_tilts_and_partial_views_and_report_them():
    cfg, plans = _plans(None, n=100)
    tilts = np.degrees([p.camera.tilt_rad for p in plans])
    assert tilts.max() > 25 and tilts.min() < 8
    assert {p.camera.fitted for p in plans} == {True, False}
    assert all(p.camera.carrier_in_view == 1.0 for p in plans if p.camera.fitted)
    assert any(p.camera.carrier_in_view < 1.0 for p in plans if not p.camera.fitted)  # the carrier partly out of view
    for p in plans:
        cam = p.camera
        inner = p.carrier.inner_half(p.carrier.floor_z)
        assert np.all(np.abs(cam.look_at[:2]) <= inner * cfg.camera.look_at_fraction[1] + cfg.camera.xy_jitter_m[1] + 1e-9)
        axis, pos = cam.T_world_cam[:3, 2], cam.T_world_cam[:3, 3]
        assert np.linalg.norm(np.cross(axis, np.asarray(cam.look_at) - pos)) < 1e-9
        assert np.degrees(np.arccos(-axis[2])) == pytest.approx(np.degrees(cam.tilt_rad), abs=1e-6)
        assert pos[2] - p.carrier.floor_z == pytest.approx(cam.height_m)
        assert cfg.camera.height_m[0] - 1e-9 <= cam.height_m and (cam.fitted or cam.height_m <= cfg.camera.height_m[1] + 1e-9)
        d = cam.to_dict()
        for key in ("tilt_rad", "tilt_azimuth_rad", "yaw_rad", "height_m", "look_at_m", "look_at_fraction", "fitted", "carrier_in_view"):
            assert key in d
    colors = {p.carrier.color_index for p in plans}
    assert len(colors) >= 5 and all(0 <= c < len(CARRIER_COLORS) for c in colors)


def test_distractors_are_placed_by_the_rules_inside_and_around():
    cfg, plans = _plans(None, n=60, overrides=["distractors.inside_count=[1, 3]", "distractors.outside_count=[2, 5]"])
    inside_total = outside_total = 0
    for p in plans:
        ids = [i.instance_id for i in p.all_instances()]
        assert sorted(ids) == list(range(1, len(ids) + 1))
        inside = [i for i in p.instances if i.category == "distractor"]
        outside = p.surroundings
        inside_total, outside_total = inside_total + len(inside), outside_total + len(outside)
        assert all(i.dynamic for i in inside) and all(not i.dynamic and i.category == "distractor" for i in outside)
        assert {i.class_id for i in inside + outside} <= {5}  # one past the objects' highest class
        assert all(i.object_id is None for i in inside + outside)  # no library object: no grasp labels
        # spawn: every dynamic body (targets, packaging, inside distractors) inside the carrier, boxes disjoint
        boxes = []
        for inst in p.instances:
            w = inst.world_vertices()
            assert inside_violation(p.carrier, w) <= 1e-9
            boxes.append((w.min(axis=0), w.max(axis=0)))
        for a in range(len(boxes)):
            for b in range(a + 1, len(boxes)):
                assert np.any(boxes[a][0] >= boxes[b][1] - 1e-9) or np.any(boxes[b][0] >= boxes[a][1] - 1e-9)
        # outside: on the table top, clear of the carrier and of each other
        assert surroundings.outside_violations(p.carrier, p.table, p.instances + p.surroundings) == []
        meta = sampling.plan_metadata(p)
        assert meta["table"]["enabled"] and len(meta["distractors"]["items"]) == len(inside) + len(outside)
        assert meta["distractors"]["outside_placed"] == len(outside) <= meta["distractors"]["outside_requested"]
    assert inside_total >= 60 and outside_total >= 120
    # a planted violation is caught: an outside distractor moved onto the carrier
    p = next(p for p in plans if p.surroundings)
    first = p.surroundings[0]
    T = first.T_world_obj.copy()
    T[:2, 3] = 0.0
    moved = [
        sampling.InstanceSpec(
            first.instance_id, "distractor", first.kind, None, first.class_id, first.vertices, first.faces, T, dynamic=False
        )
    ]
    assert any("carrier's footprint" in b for b in surroundings.outside_violations(p.carrier, p.table, moved))
    assert any("carrier's footprint" in b for b in check_rules(p.carrier, moved, cfg.objects, table=p.table))  # the generator's check


def test_no_distractors_no_table_in_topdown_and_same_seed_same_plan():
    _, plans = _plans("topdown", n=10)
    assert all(p.table is None and not p.surroundings and all(i.category != "distractor" for i in p.instances) for p in plans)
    cfg = load_config()
    a = sampling.sample_plan(cfg, _objects(), np.random.default_rng(5))
    b = sampling.sample_plan(cfg, _objects(), np.random.default_rng(5))
    assert np.array_equal(a.camera.T_world_cam, b.camera.T_world_cam) and a.table == b.table
    assert [i.kind for i in a.all_instances()] == [i.kind for i in b.all_instances()]


def _brute_force(vertices, faces, origin, dirs):
    """Nearest ray-triangle distance (Moller-Trumbore) per ray; inf on a miss."""
    tri = vertices[faces]
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    out = np.full(len(dirs), np.inf)
    for k, d in enumerate(dirs):
        p = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, p)
        ok = np.abs(det) > 1e-12
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = origin - tri[:, 0]
        u = np.einsum("ij,ij->i", s, p) * inv
        q = np.cross(s, e1)
        v = (q @ d) * inv
        t = np.einsum("ij,ij->i", e2, q) * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
        if hit.any():
            out[k] = t[hit].min()
    return out


def test_analytic_ground_matches_a_ray_cast_of_its_mesh():
    carrier = CarrierSpec("procedural", 0.6, 0.4, 0.15, 0.004, 0.004, 0.02, 0.008, 0.008, (0, 0, 1), 0.5)
    rng = np.random.default_rng(3)
    for table in (surroundings.sample_table(load_config().table, carrier, rng), None):
        v, f = surroundings.ground_mesh(table)
        origin = np.array([0.3, -0.4, 1.1])
        dirs = rng.normal(size=(400, 3)) * [0.6, 0.6, 1.0]
        dirs[:, 2] = -np.abs(dirs[:, 2])
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        got = surroundings.ground_distances(table, origin, dirs)
        want = _brute_force(v, f, origin, dirs)
        assert np.array_equal(np.isinf(got), np.isinf(want))
        np.testing.assert_allclose(got[np.isfinite(got)], want[np.isfinite(want)], atol=1e-9)
        if table is not None:
            assert np.any(np.isclose(got, (origin[2] + table.height) / -dirs[:, 2]))  # some rays pass the table and meet the floor


@pytest.mark.parametrize("shape", ["wedge", "hex_prism", "frustum", "l_bracket", "carton", "can", "bin"])
def test_generated_distractor_shapes_are_closed_centred_and_sized(shape):
    v, f = surroundings.distractor_shape(shape, 0.1, np.random.default_rng(0))
    assert shapes.signed_volume(v, f) > 0
    np.testing.assert_allclose(v.min(axis=0) + v.max(axis=0), 0.0, atol=1e-12)
    assert 0.03 <= float((v.max(axis=0) - v.min(axis=0)).max()) <= 0.1 + 1e-9
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)  # watertight: every edge shared by two faces


def test_trays_are_low_carriers_whose_objects_may_rise_above_the_rim():
    cfg, plans = _plans(None, n=100)
    trays = [p for p in plans if p.carrier.carrier_type == "tray"]
    assert 5 <= len(trays) <= 30  # tray_probability 0.15
    assert all(cfg.carrier.tray_height_m[0] <= p.carrier.height <= cfg.carrier.tray_height_m[1] for p in trays)
    assert all(p.carrier.height >= cfg.carrier.height_m[0] for p in plans if p.carrier.carrier_type == "bin")
    tray, bin_ = trays[0].carrier, next(p for p in plans if p.carrier.carrier_type == "bin").carrier
    for carrier, broken in ((tray, False), (bin_, True)):
        v, f = shapes.box((0.04, 0.04, 0.3))  # a tall box standing on the floor rises far above either rim
        T = np.eye(4)
        T[2, 3] = carrier.floor_z + 0.15 + 1e-4
        inst = sampling.InstanceSpec(2, "object", "box", "box", 3, v, f, T)
        messages = check_rules(carrier, [inst], cfg.objects)
        assert any("above the rim" in m for m in messages) == broken
        assert not any("outside the carrier" in m for m in messages)
    assert (
        load_config(scene_preset="tabletop").carrier.tray_probability == 1.0
        and load_config(scene_preset="topdown").carrier.tray_probability == 0.0
    )


def test_mesh_folder_distractors_are_read_scaled_and_used(tmp_path):
    v, f = shapes.wedge(60.0, 40.0, 20.0)  # millimetres
    (tmp_path / "clamp.obj").write_text(shapes.obj_text(v, f))
    (tmp_path / "notes.txt").write_text("not a mesh")
    meshes = surroundings.load_mesh_folder(tmp_path, 0.001, shapes.read_obj)
    assert [m[0] for m in meshes] == ["clamp"]
    np.testing.assert_allclose(meshes[0][1].max(axis=0) - meshes[0][1].min(axis=0), [0.06, 0.04, 0.02], atol=1e-9)
    cfg = load_config(
        None,
        [
            "distractors.source='mesh_folder'",
            f"distractors.mesh_folder='{tmp_path}'",
            "distractors.inside_count=[2, 2]",
            "distractors.outside_count=[1, 1]",
        ],
    )
    plan = sampling.sample_plan(cfg, _objects(), np.random.default_rng(0), distractor_meshes=meshes, distractor_class=7)
    ds = [i for i in plan.all_instances() if i.category == "distractor"]
    assert len(ds) >= 2 and {i.kind for i in ds} == {"distractor_clamp"} and {i.class_id for i in ds} == {7}
    with pytest.raises(ValueError, match="mesh_folder"):
        sampling.sample_plan(cfg, _objects(), np.random.default_rng(0))
    (tmp_path / "clamp.obj").unlink()
    with pytest.raises(ConfigError, match=r"\[distractors\] mesh_folder"):
        surroundings.load_mesh_folder(tmp_path, 1.0, shapes.read_obj)
