"""Known answers of the exact depth/mask ray casts, the camera model and the reachability verdicts."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from bingrasp.addon import bl_build, bl_compat, bl_raycast, bl_render
from bingrasp.common import frames  # noqa: E402
from bingrasp.scene import reachability, shapes  # noqa: E402
from bingrasp.scene.carrier_geometry import CarrierSpec, carrier_mesh  # noqa: E402
from bingrasp.scene.config import ReachabilityConfig, RenderConfig  # noqa: E402
from bingrasp.scene.plan import CameraSpec  # noqa: E402
from bingrasp.scene.sampling import camera_pose  # noqa: E402
from bingrasp.scene.sensors import Intrinsics  # noqa: E402

from .fixtures import CUBE, CUBE_GRASPS  # noqa: E402

pytestmark = pytest.mark.compat


def _camera(height=1.0, tilt=0.0, intr=None, target=(0.0, 0.0, 0.0)):
    intr = intr or Intrinsics(200.0, 200.0, 80.0, 60.0, 160, 120)
    return CameraSpec(intr, camera_pose(np.array(target, float), height, tilt, 0.3, 0.0), None, 0.05, 10.0)


def _plane(size=4.0):
    h = size / 2
    return np.array([[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0]], float), np.array([[0, 1, 2], [0, 2, 3]])


def test_plane_at_known_distance_gives_that_depth():
    v, f = _plane()
    rays = bl_raycast.SceneRays([(5, v, f, np.eye(4))])
    depth, ids = rays.render_depth(_camera(height=0.8))
    assert depth.dtype == np.float32 and depth.shape == (120, 160)
    np.testing.assert_allclose(depth, 0.8, atol=1e-6)  # z-depth, not ray length: constant over the plane
    assert np.all(ids == 5)


def test_tilted_plane_depth_matches_the_analytic_z_depth():
    v, f = _plane()
    cam = _camera(height=0.9, tilt=np.radians(20))
    depth, _ = bl_raycast.SceneRays([(1, v, f, np.eye(4))]).render_depth(cam)
    K, T = cam.K, cam.T_world_cam
    for r, c in [(0, 0), (60, 80), (119, 159), (10, 150)]:
        d_cam = np.array([(c + 0.5 - K[0, 2]) / K[0, 0], (r + 0.5 - K[1, 2]) / K[1, 1], 1.0])
        d_w = T[:3, :3] @ d_cam
        s = -T[2, 3] / d_w[2]  # plane z = 0: z-depth is the scale s of the ray with unit camera z
        assert depth[r, c] == pytest.approx(s, abs=1e-5)


def test_projected_point_lands_on_the_right_pixel_in_the_render(factory_scene):
    """A small emitting sphere's image is centred (to a quarter pixel) where K and T_world_cam project its centre."""
    intr = Intrinsics(150.0, 150.0, 70.3, 52.6, 160, 120)  # principal point off centre: exercises the lens shift
    cam = _camera(height=1.0, tilt=np.radians(10), intr=intr)
    point = np.array([0.07, -0.05, 0.1])
    bl_build.build_camera(cam)
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.012, location=tuple(point))
    sphere = bpy.context.active_object
    mat = bpy.data.materials.new("glow")
    bl_compat.ensure_nodes(mat)
    nodes = mat.node_tree.nodes
    emit = nodes.new("ShaderNodeEmission")
    emit.inputs[1].default_value = 50.0
    mat.node_tree.links.new(emit.outputs[0], next(n for n in nodes if n.type == "OUTPUT_MATERIAL").inputs[0])
    sphere.data.materials.append(mat)
    bl_build.build_world(0.0)
    scene = bpy.context.scene
    bl_render.configure(scene, RenderConfig(samples=4, denoise=False, max_bounces=0), 0)
    path = __import__("tempfile").mkdtemp() + "/dot.png"
    bl_render.render_rgb(scene, path)
    img = bpy.data.images.load(path)
    px = np.array(img.pixels[:]).reshape(intr.height, intr.width, 4)[::-1, :, :3].sum(axis=2)  # Blender rows go up
    uv = frames.project_points(intr.K, frames.transform_points(frames.invert(cam.T_world_cam), point[None]))[0]
    rows, cols = np.mgrid[0 : intr.height, 0 : intr.width]
    w = np.where(px > 0.05 * px.max(), px, 0.0)
    centroid = np.array([(w * (cols + 0.5)).sum(), (w * (rows + 0.5)).sum()]) / w.sum()  # pixel centres at +0.5
    assert np.abs(centroid - uv).max() < 0.25, (centroid, uv)
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector

    ndc = world_to_camera_view(scene, scene.camera, Vector(point.tolist()))
    assert ndc.x * intr.width == pytest.approx(uv[0], abs=1e-3)
    assert (1 - ndc.y) * intr.height == pytest.approx(uv[1], abs=1e-3)


def _bin_scene(extra_bodies=(), cube_at=(0.0, 0.0)):
    """A 40 x 30 x 15 cm carrier (no draft) with the fixture cube resting upright on its floor."""
    spec = CarrierSpec("procedural", 0.4, 0.3, 0.15, 0.005, 0.005, 0.0, 0.0, 0.0, (0.2, 0.2, 0.2), 0.5)
    cv, cf = carrier_mesh(spec)
    bv, bf = shapes.box((CUBE, CUBE, CUBE))
    T_cube = frames.make_transform(None, (cube_at[0], cube_at[1], spec.floor + CUBE / 2))
    pv, pf = _plane()
    bodies = [(0, pv, pf, np.eye(4)), (1, cv, cf, np.eye(4)), (2, bv, bf, T_cube), *extra_bodies]
    rays = bl_raycast.SceneRays(bodies)
    classifier = reachability.HitClassifier({1: "carrier", 2: "object", 3: "object", 4: "object"}, spec.floor_z)
    return spec, T_cube, rays, classifier


def _verdict(T_cube, rays, classifier, names, visible=(2,), camera=None):
    cfg = ReachabilityConfig()
    gripper = reachability.Gripper.from_config(cfg)
    T_world_grasp = np.array([T_cube @ CUBE_GRASPS[n][0] for n in names])
    widths = np.array([CUBE_GRASPS[n][1] for n in names])
    return reachability.classify_grasps(
        T_world_grasp,
        widths,
        np.full(len(names), 2),
        set(visible),
        rays.cast,
        classifier,
        gripper,
        cfg,
        camera or _camera(height=1.0, target=(0, 0, 0.005)),
    )


def test_free_cube_top_grasps_are_reachable_and_the_rest_rejected_for_their_reason():
    _, T_cube, rays, classifier = _bin_scene()
    v = _verdict(T_cube, rays, classifier, ["top_x", "top_y", "side", "low_x", "too_wide"])
    assert v.reason == [None, None, "approach_outside_cone", "blocked_by_floor", "width_out_of_stroke"]
    assert v.reachable.tolist() == [True, True, False, False, False]


def test_cube_against_the_wall_blocks_the_finger_on_that_side():
    spec, T_cube, rays, classifier = _bin_scene(cube_at=(0.2 - 0.005 - CUBE / 2 - 0.003, 0.0))  # 3 mm from the +x wall
    v = _verdict(T_cube, rays, classifier, ["top_x", "top_y"])
    assert v.reason[0] == "blocked_by_wall" and v.blocker[0] is None  # a finger comes down between cube and wall
    assert v.reason[1] is None  # closing along y: fingers stay clear of the wall


def test_neighbour_blocks_and_a_cover_covers():
    bv, bf = shapes.box((CUBE, CUBE, CUBE))
    beside = frames.make_transform(None, (CUBE / 2 + 0.012, 0.0, 0.005 + CUBE / 2))  # 12 mm gap on +x: inside a finger's path
    _, T_cube, rays, classifier = _bin_scene(extra_bodies=[(3, bv, bf, beside)])
    v = _verdict(T_cube, rays, classifier, ["top_x", "top_y"])
    assert (v.reason[0], v.blocker[0]) == ("blocked_by_object", 3)
    lid_v, lid_f = shapes.box((0.03, 0.03, 0.004))
    lid = frames.make_transform(None, (0.0, 0.0, 0.005 + CUBE + 0.002))  # a flat piece lying on the cube's top
    _, T_cube, rays, classifier = _bin_scene(extra_bodies=[(4, lid_v, lid_f, lid)])
    v = _verdict(T_cube, rays, classifier, ["top_x", "top_y"])
    assert v.reason == ["target_covered", "target_covered"] and v.blocker == [4, 4]


def test_out_of_view_when_the_camera_looks_elsewhere_or_the_target_is_hidden():
    _, T_cube, rays, classifier = _bin_scene()
    far_camera = _camera(height=1.0, target=(3.0, 0.0, 0.0))
    assert _verdict(T_cube, rays, classifier, ["top_x"], camera=far_camera).reason == ["out_of_view"]
    assert _verdict(T_cube, rays, classifier, ["top_x"], visible=()).reason == ["out_of_view"]


def test_interpenetration_depth_of_two_overlapping_cubes():
    bv, bf = shapes.box((CUBE, CUBE, CUBE))
    a = frames.make_transform(None, (0, 0, 0))
    b = frames.make_transform(None, (CUBE - 0.005, 0.002, 0.001))  # 5 mm overlap along x
    c = frames.make_transform(None, (CUBE + 0.001, 0, 0))  # 1 mm apart
    rays = bl_raycast.SceneRays([(1, bv, bf, a), (2, bv, bf, b), (3, bv, bf, c)])
    assert rays.penetration_depth(1, 2) == pytest.approx(0.005, abs=2e-4)
    assert rays.penetration_depth(1, 3) == 0.0


def test_bodies_that_touch_along_an_edge_do_not_interpenetrate():
    # a block tipped 45 degrees resting its edge on a cube's top: nothing inside; pressed 4 mm
    # in, its corners are 4 mm deep
    bv, bf = shapes.box((CUBE, CUBE, CUBE))
    sv, sf = shapes.box((0.03, CUBE, CUBE))  # shorter along the edge: its corners lie over the top face
    a = frames.make_transform(None, (0, 0, 0))
    R = rotation_x(np.pi / 4)
    b = frames.make_transform(R, (0.0, 0.0, CUBE / 2 + CUBE / np.sqrt(2) + 0.0002))  # edge 0.2 mm above the top face
    rays = bl_raycast.SceneRays([(1, bv, bf, a), (2, sv, sf, b)])
    assert rays.penetration_depth(1, 2) < 1e-4
    b_in = frames.make_transform(R, (0.0, 0.0, CUBE / 2 + CUBE / np.sqrt(2) - 0.004))  # edge 4 mm into the top
    rays = bl_raycast.SceneRays([(1, bv, bf, a), (2, sv, sf, b_in)])
    assert rays.penetration_depth(1, 2) == pytest.approx(0.004, abs=5e-4)


def test_a_face_with_the_wrong_winding_does_not_make_a_neighbour_interpenetrate():
    # meshes from users and packaging generators are not always consistently wound: with a
    # neighbour 0.2 mm into the cube, its far corners (50 mm out, nearest to the inward-facing
    # face) were called 50 mm deep inside
    bv, bf = shapes.box((CUBE, CUBE, CUBE))
    bf = np.array(bf)
    plus_x = np.all(np.asarray(bv)[bf][:, :, 0] > CUBE / 2 - 1e-9, axis=1)
    bf[plus_x] = bf[plus_x][:, ::-1]
    a = frames.make_transform(None, (0, 0, 0))
    overlapping = frames.make_transform(None, (CUBE - 0.0002, 0.0, 0.0))
    rays = bl_raycast.SceneRays([(1, bv, bf, a), (2, *shapes.box((CUBE, CUBE, CUBE)), overlapping)])
    assert rays.penetration_depth(1, 2) == pytest.approx(0.0002, abs=1e-4)


def rotation_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def test_unoccluded_pixels_count_an_object_hidden_behind_another():
    pv, pf = _plane()
    bv, bf = shapes.box((CUBE, CUBE, CUBE))
    lower = frames.make_transform(None, (0, 0, 0.02))
    upper = frames.make_transform(None, (0.01, 0, 0.1))  # covers most of the lower cube from above
    rays = bl_raycast.SceneRays([(0, pv, pf, np.eye(4)), (2, bv, bf, lower), (3, bv, bf, upper)])
    cam = _camera(height=1.0)
    _, ids = rays.render_depth(cam)
    full = rays.unoccluded_pixels(cam, 2)
    visible = int((ids == 2).sum())
    assert 0 < visible < full
    # alone, the lower cube covers exactly the unoccluded count
    alone = bl_raycast.SceneRays([(0, pv, pf, np.eye(4)), (2, bv, bf, lower)])
    assert int((alone.render_depth(cam)[1] == 2).sum()) == full


def test_ground_shortcut_gives_the_same_depth_and_masks_as_casting_every_pixel():
    spec = CarrierSpec("procedural", 0.3, 0.2, 0.12, 0.004, 0.004, np.radians(2), 0.008, 0.008, (0.2, 0.2, 0.2), 0.5)
    cv, cf = carrier_mesh(spec)
    bv, bf = shapes.box((CUBE, CUBE, CUBE))
    pv, pf = bl_build.ground_mesh()
    bodies = [(0, pv, pf, np.eye(4)), (1, cv, cf, np.eye(4)), (2, bv, bf, frames.make_transform(None, (0.05, 0.02, 0.03)))]
    cam = _camera(height=0.6, tilt=np.radians(15))
    full = bl_raycast.SceneRays(bodies).render_depth(cam)
    fast = bl_raycast.SceneRays(bodies, ground_id=0).render_depth(cam)
    np.testing.assert_allclose(fast[0], full[0], atol=1e-6)
    np.testing.assert_array_equal(fast[1], full[1])
    assert (full[1] == 0).any() and (full[1] == 1).any() and (full[1] == 2).any()
