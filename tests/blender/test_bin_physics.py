"""Settling with Blender's rigid bodies (bpy background mode): known resting heights, no tunnelling at the
default settings, nothing of the simulation left behind, packed spawns settle faster than drops from the rim."""

import bpy
import numpy as np
import pytest

from bingrasp.addon import bl_build, bl_physics, generator, observation
from bingrasp.common import frames
from bingrasp.scene import carrier_geometry, shapes
from bingrasp.scene.builtin_library import ensure_builtin_library
from bingrasp.scene.config import PhysicsConfig, load_config
from bingrasp.scene.plan import InstanceSpec

SPEC = carrier_geometry.CarrierSpec("procedural", 0.3, 0.2, 0.15, 0.004, 0.005, np.radians(2.0), 0.01, 0.008, (0.1, 0.2, 0.5), 0.4)
CUBE = 0.04


def _static_boxes(cfg: PhysicsConfig):
    ground = (np.array([8.0, 8.0, 0.1]), frames.make_transform(None, (0.0, 0.0, -0.05)))
    return [ground] + carrier_geometry.collision_boxes(SPEC, cfg.carrier_proxy_m)


def _body(iid, kind, verts, faces, xyz, R=None, mass=0.05, category="object"):
    T = frames.make_transform(R, xyz)
    return InstanceSpec(iid, category, kind, None, 0, verts, faces, T, mass_kg=mass, friction=0.6, restitution=0.05)


def _settle(instances, cfg=PhysicsConfig(), flips="CONVEX_HULL"):
    objects = {i.instance_id: bl_build.mesh_object(f"{i.instance_id:04d}", i.vertices, i.faces, i.T_world_obj) for i in instances}
    return objects, bl_physics.settle(objects, instances, cfg, "CONVEX_HULL", _static_boxes(cfg), (), {"flips": flips})


def test_a_cube_rests_on_the_carrier_floor_and_the_simulation_leaves_nothing_behind():
    v, f = shapes.box((CUBE, CUBE, CUBE))
    cube = _body(2, "cube", v, f, (0.02, -0.01, SPEC.floor_z + 0.05))
    meshes_before = len(bpy.data.meshes)
    objects, result = _settle([cube])
    assert result.settled and result.frames < 40
    z = cube.world_vertices()[:, 2]
    assert z.min() == pytest.approx(SPEC.floor_z, abs=0.0015)  # the proxy's top face is the inner floor (margin 0.5 mm)
    np.testing.assert_allclose(cube.T_world_obj[:2, 3], (0.02, -0.01), atol=2e-3)  # fell straight down
    # the drop pose and the settled pose are kept apart; the current pose is the settled one
    assert (
        cube.T_world_drop[2, 3] == pytest.approx(SPEC.floor_z + 0.05) and cube.T_world_settled[2, 3] < cube.T_world_drop[2, 3] - 0.02
    )  # it fell
    assert cube.T_world_obj is cube.T_world_settled
    np.testing.assert_allclose(bl_build.from_matrix(objects[2].matrix_world), cube.T_world_obj, atol=1e-6)
    assert bpy.context.scene.rigidbody_world is None
    assert not [o for o in bpy.data.objects if o.name.startswith("collision_proxy")]
    assert len(bpy.data.meshes) == meshes_before + 1  # the cube's; the proxies' meshes are gone
    assert objects[2].rigid_body is None
    bpy.context.scene.frame_set(30)  # nothing moves afterwards
    np.testing.assert_allclose(bl_build.from_matrix(objects[2].matrix_world), cube.T_world_obj, atol=1e-6)


@pytest.mark.parametrize("flips", ["BOX", "CONVEX_HULL"])
def test_light_packaging_and_a_heavy_object_dropped_from_high_up_stay_inside_and_apart(flips):
    rng = np.random.default_rng(1)
    bodies = []
    for k in range(6):  # flips of about 1 g (5 g simulated) falling 40-60 cm: about 3 m/s at the floor
        v, f = shapes.packing_flip(0.03, rng)
        x = -0.1 + 0.04 * k
        bodies.append(_body(2 + k, "flips", v, f, (x, 0.05 * (-1) ** k, SPEC.floor_z + 0.4 + 0.04 * k), None, 0.001, "packaging"))
    v, f = shapes.box((0.06, 0.04, 0.03))
    bodies.append(_body(10, "box", v, f, (0.0, 0.0, SPEC.floor_z + 0.7), None, 0.2))  # lands on the flips
    objects, result = _settle(bodies, flips=flips)
    for b in bodies:
        w = b.world_vertices()
        assert carrier_geometry.inside_violation(SPEC, w) < 0.002, b.kind  # not through the floor or a wall
        assert w[:, 2].max() < SPEC.rim_z
    rays = observation.scene_rays(type("Plan", (), {"all_instances": lambda self: bodies, "instances": bodies})(), True)
    depth = max(rays.penetration_depth(a.instance_id, b.instance_id) for k, a in enumerate(bodies) for b in bodies[k + 1 :])
    assert depth < 0.003


def test_packed_spawn_settles_the_default_bin_in_fewer_frames_than_drops_above_the_rim(tmp_path):
    library = ensure_builtin_library(tmp_path / "lib")
    base = [
        "objects.total_count=[8, 8]",
        "objects.count_per_object=[2, 4]",
        "packaging.flips_count=[20, 20]",
        "packaging.crumpled_count=[2, 2]",
    ]
    frames_by_mode = {}
    for mode in ("packed", "above_rim"):
        cfg = load_config(None, base + [f"physics.spawn='{mode}'"])
        ctx = generator.prepare_context(cfg, library, 123)
        total = 0
        for index in range(3):
            plan, objects = generator._compose(ctx, index, 0)
            total += generator._settle(plan, objects, cfg).frames
        frames_by_mode[mode] = total
    assert frames_by_mode["packed"] < frames_by_mode["above_rim"]


def test_a_box_flip_rests_on_its_grown_box_and_gets_its_own_scale_back():
    v, f = shapes.packing_flip(0.035, np.random.default_rng(2))
    flip = _body(2, "flips", v, f, (0.0, 0.0, SPEC.floor_z + 0.03), None, 0.001, "packaging")
    cfg = PhysicsConfig()
    objects, result = _settle([flip], cfg, flips="BOX")
    assert result.settled
    np.testing.assert_allclose(objects[2].scale, (1.0, 1.0, 1.0), atol=1e-6)
    np.testing.assert_allclose(flip.T_world_obj[:3, :3], np.eye(3), atol=2e-3)  # lands flat on its box
    half_z = v[:, 2].max()
    bottom = flip.world_vertices()[:, 2].min()
    assert bottom == pytest.approx(SPEC.floor_z + cfg.box_padding * half_z, abs=0.0007)  # the grown box, not the mesh, touches


def test_box_shape_refuses_a_mesh_whose_box_is_off_its_origin():
    v, f = shapes.box((0.03, 0.02, 0.01))
    off = _body(2, "flips", v + 0.01, f, (0.0, 0.0, SPEC.floor_z + 0.03), None, 0.01, "packaging")
    with pytest.raises(ValueError, match="centred on its origin"):
        _settle([off], flips="BOX")
    assert bpy.context.scene.rigidbody_world is None  # refused before anything was made


def test_the_annotated_pose_is_the_rendered_pose_for_a_cube_lying_at_90_degrees_pitch():
    v, f = shapes.box((CUBE, 0.6 * CUBE, 0.8 * CUBE))
    c, s = np.cos(np.pi / 2 - 1e-4), np.sin(np.pi / 2 - 1e-4)  # Euler XYZ's gimbal lock: pitch 90 deg
    R = np.array([[np.cos(0.7), -np.sin(0.7), 0], [np.sin(0.7), np.cos(0.7), 0], [0, 0, 1]]) @ np.array(
        [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
    )
    cube = _body(2, "cube", v, f, (0.0, 0.0, SPEC.floor_z + 0.03), R)
    objects, result = _settle([cube])
    assert result.settled and abs(cube.T_world_obj[2, 0]) > 0.999  # still standing on its x face
    M = np.array(objects[2].matrix_world, dtype=float)
    np.testing.assert_allclose(M, cube.T_world_obj, atol=1e-6)
    np.testing.assert_allclose(cube.T_world_obj[:3, :3] @ cube.T_world_obj[:3, :3].T, np.eye(3), atol=1e-12)


def test_projected_silhouettes_give_the_ray_cast_counts_of_a_settled_bin(tmp_path):
    from bingrasp.scene import silhouette

    library = ensure_builtin_library(tmp_path / "lib")
    cfg = load_config(None, ["objects.total_count=[8, 8]", "packaging.flips_count=[6, 6]", "packaging.crumpled_count=[1, 1]"])
    ctx = generator.prepare_context(cfg, library, 5)
    built = generator.build_scene(ctx, 0)
    projected = 0
    for inst in built.plan.all_instances():
        reference = built.rays.unoccluded_pixels(built.plan.camera, inst.instance_id)
        assert observation.unoccluded_pixels(built.rays, built.plan.camera, inst.instance_id) == reference, inst.kind
        projected += len(inst.faces) <= silhouette.MAX_TRIANGLES
    assert projected >= 2  # the carrier and at least one box went the projection's way
