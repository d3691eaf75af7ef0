"""The picking benchmark's PyBullet world on cases whose answer is known."""

import numpy as np
import pytest

from bingrasp.common.frames import invert, make_transform, project_points, transform_points
from bingrasp.scene.hand_room import TopDownExecution
from bingrasp.sim.picking.bench import run_round
from bingrasp.sim.picking.objects import ObjectSpec, random_urdf_test_split
from bingrasp.sim.picking.world import PickingConfig, PickingWorld

AIM_15MM = TopDownExecution(grasp_depth_m=0.015)  # the pad depth these rounds were recorded with


@pytest.fixture
def world(tmp_path):
    w = PickingWorld(PickingConfig(width=160, height=120, fx=114.25, fy=114.25, cx=80.0, cy=60.0), tmp_path)
    yield w
    w.close()


def place_box(world, xyz, size=(0.05, 0.03, 0.04), yaw=0.0):
    from scipy.spatial.transform import Rotation

    body = world._create(
        ObjectSpec("box", primitive="box", size_m=size, mass_kg=0.1), list(xyz), Rotation.from_euler("z", yaw).as_quat().tolist()
    )
    world.settle()
    return body


def top_down(world, xyz, yaw=0.0):
    """T_world_grasp: approach straight down (grasp z = world -z), closing axis at ``yaw`` from world x."""
    c, s = np.cos(yaw), np.sin(yaw)
    y = np.array([c, s, 0.0])
    z = np.array([0.0, 0.0, -1.0])
    return make_transform(np.column_stack([np.cross(y, z), y, z]), xyz)


def test_depth_matches_the_camera_model(world):
    depth = world.render_depth()
    cfg = world.config
    assert depth[60, 80] == pytest.approx(cfg.camera_height_m, abs=2e-3)  # the floor under the camera
    place_box(world, (0.06, -0.04, 0.03))
    depth = world.render_depth()
    top = np.array([[0.06, -0.04, 0.04]])  # top face centre in the world
    p_cam = transform_points(invert(cfg.T_world_cam), top)
    ((u, v),) = project_points(cfg.K, p_cam)
    assert depth[int(v), int(u)] == pytest.approx(p_cam[0, 2], abs=3e-3)
    assert u > 80 and v > 60  # +x is right in the image, world -y is down


def test_centred_grasp_picks_the_box(world):
    place_box(world, (0.0, 0.0, 0.03))
    success, body = world.execute(top_down(world, (0.0, 0.0, 0.025), yaw=np.pi / 2), 0.03)
    assert success and body is not None
    assert world.objects == {}


def test_grasp_beside_the_box_fails(world):
    place_box(world, (0.0, 0.0, 0.03))
    success, body = world.execute(top_down(world, (0.12, 0.08, 0.02)), 0.03)
    assert not success and body is None and len(world.objects) == 1


def test_round_with_a_scripted_planner(world):
    cfg = world.config

    def oracle(depth, K, rng, workspace):
        # grasp the first object's centre from above, closing along world y
        if not world.objects:
            return []
        body = next(iter(world.objects))
        p = np.array(world.client.getBasePositionAndOrientation(body)[0])
        T_world_grasp = top_down(world, p + [0, 0, 0.0], yaw=np.pi / 2)
        return [(invert(cfg.T_world_cam) @ T_world_grasp, 0.04)]

    log = run_round(world, oracle, "packed", round_index=0, seed=3, objects_per_round=3)
    assert log.placed >= 2
    assert log.attempts and log.successes >= 1
    assert log.end_reason in {"cleared", "two failures in a row", "attempt limit"}


def test_same_seed_same_scene(tmp_path):
    positions = []
    for _ in range(2):
        w = PickingWorld(PickingConfig(width=64, height=48, fx=45.7, fy=45.7, cx=32, cy=24), tmp_path)
        from bingrasp.common.seeding import derive_rng
        from bingrasp.sim.picking.objects import sample_objects

        rng = derive_rng(5, "picking", "pile", 1)
        w.fill(sample_objects(4, rng), "pile", rng)
        positions.append(sorted(tuple(np.round(w.client.getBasePositionAndOrientation(b)[0], 6)) for b in w.objects))
        w.close()
    assert positions[0] == positions[1]


def test_test_split_is_every_tenth_random_urdf():
    paths = random_urdf_test_split()
    assert len(paths) == 100 and paths[0].endswith("000/000.urdf") and paths[1].endswith("010/010.urdf")


def test_outcome_names_why_a_grasp_failed(world):
    L, W, _ = world.config.carrier_inner_m
    place_box(world, (0.0, W / 2 - 0.04, 0.03))
    # closing across the carrier: the 20 cm palm comes down on the wall top, the guarded descent stops there
    wall = world.grasp(top_down(world, (0.0, W / 2 - 0.04, 0.03), yaw=np.pi / 2), 0.03)
    assert not wall.success and wall.reason == "hand hit the carrier" and wall.hit_carrier
    assert wall.hand_error_m > 0.03
    empty = world.grasp(top_down(world, (0.1, -0.05, 0.02)), 0.03)
    assert empty.reason == "closed on nothing" and empty.opening_closed_m < 0.004
    picked = world.grasp(top_down(world, (0.0, W / 2 - 0.04, 0.03), yaw=0.0), 0.03)  # along the wall: the palm fits
    assert picked.success and picked.reason == "picked"


def test_guarded_descent_stops_on_the_object_instead_of_pushing_it(world):
    body = place_box(world, (0.0, 0.0, 0.03), size=(0.05, 0.10, 0.04))
    before = np.array(world.client.getBasePositionAndOrientation(body)[0])
    out = world.grasp(top_down(world, (0.0, 0.0, 0.02), yaw=np.pi / 2), 0.03)  # closing along the 10 cm side: fingers land on top
    after = np.array(world.client.getBasePositionAndOrientation(body)[0])
    assert not out.success and out.reason == "landed on an object"
    assert np.linalg.norm(after - before) < 0.01


def test_packed_layout_leaves_gaps_a_finger_can_enter(tmp_path):
    from bingrasp.common.seeding import derive_rng
    from bingrasp.sim.picking.objects import sample_objects

    w = PickingWorld(PickingConfig(width=64, height=48, fx=45.7, fy=45.7, cx=32, cy=24), tmp_path)
    try:
        rng = derive_rng(0, "picking", "packed", 2)
        w.fill(sample_objects(6, rng, primitive_share=1.0), "packed", rng)  # primitives: their AABBs are their shapes
        assert len(w.objects) == 6
        boxes = [tuple(np.array(v) for v in w.client.getAABB(b)) for b in w.objects]
        gaps = []
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                (lo1, hi1), (lo2, hi2) = boxes[i], boxes[j]
                sep = np.maximum(lo2[:2] - hi1[:2], lo1[:2] - hi2[:2])  # per axis separation (negative: overlap)
                gaps.append(sep.max())
        assert min(gaps) > 0.015  # a 14 mm finger fits between any two neighbours (the layout asks for 25-45 mm)
        L, W, _ = w.config.carrier_inner_m
        assert all(abs(lo[0]) < L / 2 and abs(hi[0]) < L / 2 and abs(lo[1]) < W / 2 and abs(hi[1]) < W / 2 for lo, hi in boxes)
    finally:
        w.close()


def test_a_fresh_round_does_not_depend_on_what_ran_before(tmp_path):
    # planners run one after another in one process: each round gets a world of its own, so an
    # earlier planner's picks (body ids, contact caches) cannot change a later planner's round
    from bingrasp.picking.planners import HighestPointPlanner, RandomForegroundPlanner
    from bingrasp.picking.planning import CameraPlanner
    from bingrasp.sim.picking.bench import run_fresh_round

    cfg = PickingConfig(width=160, height=120, fx=114.25, fy=114.25, cx=80.0, cy=60.0)
    highest, random = CameraPlanner(HighestPointPlanner(), AIM_15MM), CameraPlanner(RandomForegroundPlanner(), AIM_15MM)

    def summary(log):
        return [(a.reason, np.round(a.T_cam_grasp, 9).tolist()) for a in log.attempts], log.end_reason

    alone = summary(run_fresh_round(cfg, tmp_path, highest, "pile", 1, 5, 4))
    for i in range(2):
        run_fresh_round(cfg, tmp_path, random, "pile", i, 5, 4)
    assert summary(run_fresh_round(cfg, tmp_path, highest, "pile", 1, 5, 4)) == alone


def test_an_object_that_swings_in_the_jaw_still_counts_as_held(world):
    """A bar pinched 4 cm off its centre and hanging 50 deg from level touches both pads: held."""
    import pybullet
    from scipy.spatial.transform import Rotation

    c, gripper = world.client, world.config.gripper
    pinch = np.array([0.0, 0.0, world.config.carrier_inner_m[2] + 0.15])
    T_world_hand = top_down(world, pinch, yaw=np.pi / 2) @ invert(gripper.T_hand_grasp)  # closing along world y
    pos, orn = T_world_hand[:3, 3].tolist(), Rotation.from_matrix(T_world_hand[:3, :3]).as_quat().tolist()
    c.resetBasePositionAndOrientation(world.hand, pos, orn)
    world._hand_target(T_world_hand)
    for j in (0, 1):
        c.resetJointState(world.hand, j, 0.02, 0.0)
    swing = Rotation.from_euler("y", 50, degrees=True)  # about the closing axis, as a pendulum swings
    centre = pinch + swing.apply([0.04, 0.0, 0.0])
    body = world._create(
        ObjectSpec("bar", primitive="box", size_m=(0.12, 0.02, 0.02), mass_kg=0.1), centre.tolist(), swing.as_quat().tolist()
    )
    c.setGravity(0, 0, 0)
    for j in (0, 1):
        c.setJointMotorControl2(world.hand, j, pybullet.VELOCITY_CONTROL, targetVelocity=-0.1, force=world.config.force_n)
    for _ in range(60):
        c.stepSimulation()
    c.setGravity(0, 0, -9.81)
    for _ in range(60):
        c.stepSimulation()
    centre_now, orn_now = c.getBasePositionAndOrientation(body)
    tilt_deg = np.degrees(np.arccos(abs(Rotation.from_quat(orn_now).apply([1.0, 0.0, 0.0])[0])))
    assert tilt_deg > 40  # still hanging off level: the pinch did not square it up
    assert np.linalg.norm(np.array(centre_now) - pinch) > 0.03  # its centre is far from the pads' midpoint
    assert world.held_bodies() == [body]


def test_a_sensor_model_reads_the_rendered_depth_with_its_shadow(tmp_path):
    """--sensor kinect_v1: the projector's shadow beside a tall box on the side its baseline says, of its width."""
    from bingrasp.scene.sensor_presets import sensor_model

    w = PickingWorld(PickingConfig(sensor="kinect_v1"), tmp_path)
    try:
        place_box(w, (0.0, 0.0, 0.04), size=(0.05, 0.03, 0.08))
        exact = w.render_depth()  # no rng: the exact depth
        read = w.render_depth(np.random.default_rng(0))
    finally:
        w.close()
    cfg, model = w.config, sensor_model("kinect_v1")
    box = exact < cfg.camera_height_m - 0.05  # the box's top face
    rows = np.flatnonzero(box.any(axis=1))
    cols = np.flatnonzero(box.any(axis=0))
    band = rows[len(rows) // 4 : -len(rows) // 4]  # rows well inside the box
    assert (exact[band] > 0).all()  # the exact depth has a reading everywhere over the floor
    z_top, z_floor = cfg.camera_height_m - 0.08, cfg.camera_height_m
    width = cfg.fx * model.baseline_m * (1 / z_top - 1 / z_floor)  # pixels (about 3.5)
    assert model.baseline_dir == 1  # the projector towards +u: the shadow falls on the -u side of the box
    left = read[np.ix_(band, np.arange(cols[0] - int(width) + 1, cols[0]))]
    right = read[np.ix_(band, np.arange(cols[-1] + 2, cols[-1] + 2 + int(width)))]
    assert (left == 0).mean() > 0.8 and (right == 0).mean() < 0.2
    assert (read[band][:, cols[0] - int(width) - 8 : cols[0] - int(width) - 3] > 0).mean() > 0.8  # the floor beyond it kept
