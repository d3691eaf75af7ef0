"""The picking benchmark's PyBullet view of a scene plan (sim/picking/plan_view.py), and the classic world kept as it was."""

import dataclasses
import json

import numpy as np
import pytest

from bingrasp.common.frames import transform_points
from bingrasp.common.seeding import derive_rng
from bingrasp.scene.carrier_geometry import inside_violation, sample_carrier
from bingrasp.scene.hand_room import TopDownExecution
from bingrasp.sim.picking.plan_bins import (
    MODE_SPAWN,
    T_pick_scene,
    bench_scene_config,
    carrier_inner_m,
    hand_footprints,
    load_scene_config,
)
from bingrasp.sim.picking.plan_view import PlanWorld, SceneBins
from bingrasp.sim.picking.world import PickingConfig, PickingWorld

AIM_15MM = TopDownExecution(grasp_depth_m=0.015)  # the pad depth these rounds were recorded with

SMALL = {"width": 160, "height": 120, "fx": 114.25, "fy": 114.25, "cx": 80.0, "cy": 60.0}


@pytest.fixture(scope="module")
def bins():
    return SceneBins(load_scene_config())  # the shallow preset: what the demo renders for training


def test_carrier_floor_walls_and_rim_match_the_plan(tmp_path):
    scene = load_scene_config()
    carrier = sample_carrier(scene.carrier, np.random.default_rng(4))
    assert carrier.draft_rad > 0
    config = PickingConfig(**SMALL, carrier_inner_m=carrier_inner_m(carrier), camera_height_m=0.8)
    world = PlanWorld(config, tmp_path, carrier)
    try:
        c = world.client
        T = T_pick_scene(carrier)
        assert T[2, 3] == pytest.approx(-carrier.floor_z)
        hit = c.rayTest([0.05, -0.03, 0.5], [0.05, -0.03, -0.5])[0]
        assert hit[0] == world.carrier and hit[3][2] == pytest.approx(0.0, abs=1e-6)  # the inner floor's top at z_pick = 0
        for z_pick in (0.005, 0.5 * config.carrier_inner_m[2], config.carrier_inner_m[2] - 0.003):
            half = carrier.inner_half(z_pick + carrier.floor_z)  # the drafted inner wall at that height, scene frame
            for axis in (0, 1):
                for sign in (1, -1):
                    end = [0.0, 0.0, z_pick]
                    end[axis] = sign * 1.0
                    hit = c.rayTest([0.0, 0.0, z_pick], end)[0]
                    assert hit[0] == world.carrier
                    assert abs(hit[3][axis]) == pytest.approx(half[axis], abs=2e-4)
        depth = world.render_depth()
        assert depth[60, 80] == pytest.approx(config.camera_height_m, abs=2e-3)  # the camera sees the visual mesh's floor
        rim = depth[(depth > 0) & (depth < config.camera_height_m - 0.02)]
        assert rim.min() == pytest.approx(config.camera_height_m - config.carrier_inner_m[2], abs=3e-3)  # the rim's top
    finally:
        world.close()


def test_modes_map_onto_the_samplers_spawn_options():
    base = load_scene_config()
    for mode, (spawn, orientation) in MODE_SPAWN.items():
        cfg = bench_scene_config(base, mode, 4, clutter="none")
        assert (cfg.physics.spawn, cfg.objects.orientation) == (spawn, orientation)
        assert cfg.objects.total_count == (4, 4) and cfg.objects.count_per_object == (1, 1)
        assert cfg.packaging.flips_count == (0, 0) and cfg.packaging.crumpled_count == (0, 0)
        assert cfg.distractors.inside_count == (0, 0) and cfg.distractors.outside_count == (0, 0)
        plan = bench_scene_config(base, mode, 4)  # clutter "plan": the base's packaging and inside distractors, none around
        assert plan.packaging == base.packaging and plan.distractors.inside_count == base.distractors.inside_count
        assert (
            plan.distractors.outside_count == (0, 0)
            and dataclasses.replace(plan, packaging=cfg.packaging, distractors=cfg.distractors) == cfg
        )
        assert cfg.carrier.tray_probability == 0.0  # always a carrier, never a training scene's low tray
        assert (
            cfg.carrier == dataclasses.replace(base.carrier, tray_probability=0.0, footprints_m=((0.6, 0.4),)) and cfg.camera == base.camera
        )
    # only carriers a 204 mm palm can work in; the largest one when none is wide enough
    assert hand_footprints(((0.3, 0.2), (0.4, 0.3), (0.6, 0.4)), 0.204) == ((0.6, 0.4),)
    assert hand_footprints(((0.3, 0.2), (0.4, 0.3)), 0.204) == ((0.4, 0.3),)
    with pytest.raises(ValueError):
        bench_scene_config(base, "heap", 4)
    with pytest.raises(ValueError, match="clutter 'some'"):
        bench_scene_config(base, "pile", 4, clutter="some")


def test_held_out_urdfs_are_read_by_the_one_urdf_reader_as_pybullet_loads_them(tmp_path):
    """object_mesh (sim/urdf_mesh.py, the collision geometry) gives the OBJ's own vertices times the URDF's scale, then its origin."""
    from scipy.spatial.transform import Rotation

    from bingrasp.scene import shapes
    from bingrasp.sim.picking.objects import ObjectSpec, random_urdf_test_split
    from bingrasp.sim.picking.plan_bins import object_mesh

    for urdf in random_urdf_test_split()[::25]:
        vertices, faces = object_mesh(ObjectSpec("u", urdf=urdf))
        name = urdf.rsplit("/", 1)[1].replace(".urdf", ".obj")
        raw, raw_faces = shapes.read_obj(urdf.rsplit("/", 1)[0] + "/" + name)
        assert np.array_equal(vertices, raw * 0.015) and np.array_equal(faces, raw_faces)  # random_urdfs: scale 0.015, no offset
    box_v, box_f = shapes.box((0.02, 0.04, 0.06))
    (tmp_path / "part.obj").write_text(shapes.obj_text(box_v, box_f))
    (tmp_path / "part.urdf").write_text(
        '<robot name="r"><link name="l">'
        '<visual><geometry><sphere radius="0.3"/></geometry></visual>'  # the visual is not what collides
        '<collision><origin xyz="0.1 -0.2 0.05" rpy="0.3 0 1.2"/><geometry><mesh filename="part.obj" scale="2 1 0.5"/></geometry></collision>'
        "</link></robot>"
    )
    vertices, faces = object_mesh(ObjectSpec("part", urdf=str(tmp_path / "part.urdf")))
    R = Rotation.from_euler("xyz", [0.3, 0.0, 1.2]).as_matrix()
    expected = np.round(box_v, 6) * [2.0, 1.0, 0.5] @ R.T + [0.1, -0.2, 0.05]  # scale first, then the origin
    assert np.allclose(vertices, expected, atol=1e-12) and np.array_equal(faces, box_f)


def test_urdfs_are_fitted_to_the_stroke_as_the_classic_world_fits_them(tmp_path):
    from scipy.spatial.transform import Rotation

    from bingrasp.sim.picking.objects import ObjectSpec, random_urdf_test_split
    from bingrasp.sim.picking.plan_bins import classic_fit_scale, object_mesh

    classic = PickingWorld(PickingConfig(**SMALL), tmp_path)
    try:
        for k, urdf in enumerate(random_urdf_test_split()[:40:8]):
            spec = ObjectSpec(f"u{k}", urdf=urdf)
            R = Rotation.random(random_state=k)
            old = classic._create(spec, [0.0, 0.0, 1.0 + k], R.as_quat().tolist())  # the classic fit, at load time
            vertices, _ = object_mesh(spec)
            scale = classic_fit_scale(vertices, R.as_matrix(), classic.config.fit_width_m)
            new = classic.client.loadURDF(urdf, [0.0, 0.0, 1.0 + k], R.as_quat().tolist(), globalScaling=scale)
            extent = [np.subtract(*reversed(classic.client.getAABB(b))) for b in (old, new)]
            assert np.allclose(extent[0], extent[1], atol=1e-5)
    finally:
        classic.close()


@pytest.mark.parametrize("mode", ["pile", "packed"])
def test_objects_settle_inside_the_carrier_and_the_seed_fixes_them(tmp_path, bins, mode):
    config = PickingConfig(**SMALL)
    poses = []
    for _ in range(2):
        world = bins.build_world(config, tmp_path, mode, 2, 11, 4)
        try:
            carrier = world.plan.carrier
            assert world.config.carrier_inner_m == carrier_inner_m(carrier)
            assert len(world.objects) >= 3  # at most one may bounce out (and is removed)
            for body, T_scene_obj in world.poses_scene().items():
                points_scene = transform_points(T_scene_obj, world.vertices[body])
                assert inside_violation(carrier, points_scene) < 0.004  # the sampler's own inside rule (a hull's margin of slack)
                assert points_scene[:, 2].max() < carrier.rim_z + 0.08
            T_pick_obj = {b: world.T_pick_scene @ T for b, T in world.poses_scene().items()}
            poses.append(sorted((world.objects[b].name, tuple(np.round(T[:3, 3], 6))) for b, T in T_pick_obj.items()))
        finally:
            world.close()
    assert poses[0] == poses[1]


def test_packed_objects_stand_upright(tmp_path, bins):
    world = bins.build_world(PickingConfig(**SMALL), tmp_path, "packed", 0, 3, 4)
    try:
        released = {inst.object_id: inst.T_world_obj for inst in world.plan.instances}
        assert all(abs(T[2, 2] - 1.0) < 1e-9 for T in released.values())  # released in the upright frame, turned about z only
        assert all(T[2, 3] - world.plan.carrier.floor_z < 0.2 for T in released.values())  # just above the floor, not above the rim
    finally:
        world.close()


@pytest.mark.parametrize("mode", ["pile", "packed"])
def test_a_round_runs_to_its_end_in_both_modes(tmp_path, bins, mode):
    from bingrasp.picking.planners import HighestPointPlanner
    from bingrasp.picking.planning import CameraPlanner
    from bingrasp.sim.picking.bench import run_fresh_round

    log = run_fresh_round(PickingConfig(**SMALL), tmp_path, CameraPlanner(HighestPointPlanner(), AIM_15MM), mode, 0, 5, 3, bins=bins)
    assert log.placed >= 2 and log.attempts
    assert log.end_reason in {"cleared", "two failures in a row", "attempt limit", "no proposal"}
    assert log.removed == log.successes <= log.placed


# captured from the committed world (66ff648) before the scene view existed: seed 7, round 1, 4 objects, SMALL camera
CLASSIC_POSES = {
    "pile": [
        ("590", [0.0401889, -0.01194, 0.0121666]),
        ("cylinder_1", [-0.0634303, 0.0290003, 0.0190394]),
        ("430", [-0.1007259, -0.0014271, 0.0168501]),
        ("660", [-0.0785937, 0.0091543, 0.040552]),
    ],
    "packed": [
        ("box_0", [-0.0391132, -0.0665601, 0.0179314]),
        ("090", [0.0415514, -0.0555548, 0.0077605]),
        ("870", [-0.0180272, 0.0586406, 0.0273066]),
        ("860", [0.0873887, 0.0472531, 0.0073646]),
    ],
}
CLASSIC_PACKED_ROUND = (
    ["picked"] * 4,
    "cleared",
    [[-0.028031, -0.060066, 0.915], [-0.042321, 0.065405, 0.879127], [0.044048, 0.052057, 0.915], [0.090971, -0.051418, 0.903774]],
)


@pytest.mark.parametrize("mode", ["pile", "packed"])
def test_classic_bins_are_the_old_world(tmp_path, mode):
    from bingrasp.sim.picking.objects import sample_objects

    world = PickingWorld(PickingConfig(**SMALL), tmp_path)
    try:
        rng = derive_rng(7, "picking", mode, 1)
        world.fill(sample_objects(4, rng), mode, rng)
        got = [(world.objects[b].name, list(world.client.getBasePositionAndOrientation(b)[0])) for b in sorted(world.objects)]
    finally:
        world.close()
    assert [name for name, _ in got] == [name for name, _ in CLASSIC_POSES[mode]]
    for (_, p), (_, q) in zip(got, CLASSIC_POSES[mode]):
        assert np.allclose(p, q, atol=2e-7)


def test_classic_round_is_the_old_round(tmp_path):
    from bingrasp.picking.planners import HighestPointPlanner
    from bingrasp.picking.planning import CameraPlanner
    from bingrasp.sim.picking.bench import run_fresh_round

    log = run_fresh_round(PickingConfig(**SMALL), tmp_path, CameraPlanner(HighestPointPlanner(), AIM_15MM), "packed", 1, 7, 4)
    reasons, end, positions = CLASSIC_PACKED_ROUND
    assert [a.reason for a in log.attempts] == reasons and log.end_reason == end
    assert np.allclose([a.T_cam_grasp[:3, 3] for a in log.attempts], positions, atol=2e-6)


def test_bench_records_the_bins(tmp_path):
    from bingrasp.picking.cli import main

    for bins in ("scene", "classic"):
        out = tmp_path / bins
        rc = main(
            [
                "bench",
                "--planners",
                "highest",
                "--modes",
                "pile",
                "--rounds",
                "1",
                "--objects",
                "2",
                "--bins",
                bins,
                "--intrinsics",
                "114.25,114.25,80,60,160,120",
                "--out",
                str(out),
            ]
        )
        assert rc == 0
        meta = json.loads((out / "results.json").read_text())["meta"]
        assert meta["bins"] == bins and meta["seconds_per_round"] > 0
        assert (meta["scene_bins"] is None) == (bins == "classic")
        assert meta["clutter"] == ("plan" if bins == "scene" else "none")  # the default of each
        assert all(row["seconds_per_round"] > 0 for row in json.loads((out / "results.json").read_text())["results"])
        assert f"Bins: {bins}" in (out / "results.md").read_text()


def test_bench_refuses_clutter_in_classic_bins():
    from bingrasp.picking.cli import main

    with pytest.raises(SystemExit):
        main(["bench", "--planners", "highest", "--bins", "classic", "--clutter", "plan"])
