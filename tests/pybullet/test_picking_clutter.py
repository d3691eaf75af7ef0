"""The plan's clutter in the picking benchmark's PyBullet view (sim/picking/clutter.py), and ``--clutter none`` kept as it was."""

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bingrasp.common.frames import invert, make_transform
from bingrasp.scene import shapes
from bingrasp.scene.carrier_geometry import inside_violation, sample_carrier
from bingrasp.scene.hand_room import TopDownExecution
from bingrasp.scene.plan import InstanceSpec
from bingrasp.sim.bullet import pybullet
from bingrasp.sim.picking.clutter import ClutterPhysics, create_clutter, is_clutter
from bingrasp.sim.picking.plan_bins import carrier_inner_m, load_scene_config
from bingrasp.sim.picking.plan_view import PlanWorld, SceneBins
from bingrasp.sim.picking.world import PickingConfig

AIM_15MM = TopDownExecution(grasp_depth_m=0.015)  # the pad depth these rounds were recorded with

SMALL = {"width": 160, "height": 120, "fx": 114.25, "fy": 114.25, "cx": 80.0, "cy": 60.0}


@pytest.fixture(scope="module")
def scene():
    return load_scene_config()  # the shallow preset: up to 30 flips, 3 crumpled papers, 2 distractors inside


def top_down(xyz, yaw=0.0):
    """T_world_grasp: approach straight down (grasp z = world -z), closing axis at ``yaw`` from world x."""
    y = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    z = np.array([0.0, 0.0, -1.0])
    return make_transform(np.column_stack([np.cross(y, z), y, z]), xyz)


def test_plan_clutter_becomes_bodies_at_the_plans_poses(tmp_path, scene):
    bins = SceneBins(scene, clutter="plan")
    plan, specs, config = bins.plan("packed", 1, 11, 4, PickingConfig(**SMALL))
    clutter = [inst for inst in plan.instances if is_clutter(inst)]
    kinds = {inst.kind for inst in clutter}
    assert "flips" in kinds and any(k.startswith("distractor_") for k in kinds)  # this round draws both
    assert all(inst.dynamic for inst in clutter)  # the distractors around the carrier are left out
    physics = ClutterPhysics.from_scene_config(scene)
    world = PlanWorld(config, tmp_path, plan.carrier, scene.physics.carrier_proxy_m, physics)
    try:
        objects = world.load_plan(plan, specs)
        assert len(objects) == 4 and len(world.clutter) == len(clutter)  # N packaging items and distractors: N more bodies
        c = world.client
        for body, inst in world.clutter.items():
            T_pick = world.T_pick_scene @ inst.T_world_drop
            position, quaternion = c.getBasePositionAndOrientation(body)
            assert np.allclose(position, T_pick[:3, 3], atol=1e-6)
            assert np.allclose(Rotation.from_quat(quaternion).as_matrix(), T_pick[:3, :3], atol=1e-6)
            assert c.getDynamicsInfo(body, -1)[0] == pytest.approx(max(inst.mass_kg, scene.physics.min_mass_kg))
            assert c.getDynamicsInfo(body, -1)[1] == pytest.approx(inst.friction)
            shape = c.getCollisionShapeData(body, -1)[0]
            if inst.kind == "flips":  # [physics] flips_collision_shape = "BOX": the bounding box grown by box_padding
                assert shape[2] == pybullet.GEOM_BOX
                size = (inst.vertices.max(axis=0) - inst.vertices.min(axis=0)) * (1 + scene.physics.box_padding)
                assert np.allclose(shape[3], size, atol=1e-6)
            else:
                assert shape[2] == pybullet.GEOM_MESH  # a convex hull
        world.settle()
        for body, inst in world.clutter.items():  # settled inside the carrier, on the floor or on what lies there
            position, quaternion = c.getBasePositionAndOrientation(body)
            points_scene = inst.vertices @ Rotation.from_quat(quaternion).as_matrix().T + position - world.T_pick_scene[:3, 3]
            assert inside_violation(plan.carrier, points_scene) < 0.004
            assert points_scene[:, 2].min() > plan.carrier.floor_z - 0.003
    finally:
        world.close()


def _world_state(world) -> list:
    c = world.client
    kinds = {**{b: s.name for b, s in world.objects.items()}, **{b: i.kind for b, i in world.clutter.items()}}
    return sorted((kinds[b], tuple(np.round(c.getBasePositionAndOrientation(b)[0], 6))) for b in kinds)


@pytest.mark.parametrize("mode", ["pile", "packed"])
def test_same_seed_same_world_with_clutter(tmp_path, scene, mode):
    bins = SceneBins(scene, clutter="plan")
    states = []
    for _ in range(2):
        world = bins.build_world(PickingConfig(**SMALL), tmp_path, mode, 2, 11, 4)
        try:
            assert world.clutter and len(world.objects) >= 3
            states.append(_world_state(world))
        finally:
            world.close()
    assert states[0] == states[1]


# captured from the committed view (25305f5) before clutter came in: seed 11, round 2, 4 objects, SMALL camera
PREVIOUS_SCENE_POSES = {
    "pile": [
        ("cylinder_2", [0.1885219, -0.0525028, 0.0150935]),
        ("360", [0.0593151, -0.1046671, 0.0171695]),
        ("890", [0.0737002, 0.0054732, 0.0153428]),
        ("300", [-0.1375274, 0.0090595, 0.0147098]),
    ],
    "packed": [
        ("300", [-0.202078, 0.0015354, 0.0217473]),
        ("870", [-0.1215203, 0.1165282, 0.0261748]),
        ("530", [0.1266073, 0.1298299, 0.013186]),
        ("cylinder_2", [-0.0391995, -0.0849812, 0.0153126]),
    ],
}
# the same commit's round: highest+clearance, packed, seed 7, round 0, 4 objects
PREVIOUS_SCENE_ROUND = (["slipped on lift", "picked"], "no proposal", [[-0.035967, 0.035967, 1.161765], [-0.035969, 0.025692, 1.155142]])


@pytest.mark.parametrize("mode", ["pile", "packed"])
def test_clutter_none_is_the_scene_bins_before_clutter(tmp_path, scene, mode):
    world = SceneBins(scene, clutter="none").build_world(PickingConfig(**SMALL), tmp_path, mode, 2, 11, 4)
    try:
        assert not any(is_clutter(inst) for inst in world.plan.instances) and world.clutter == {}
        got = [(world.objects[b].name, list(world.client.getBasePositionAndOrientation(b)[0])) for b in sorted(world.objects)]
    finally:
        world.close()
    assert [name for name, _ in got] == [name for name, _ in PREVIOUS_SCENE_POSES[mode]]
    for (_, p), (_, q) in zip(got, PREVIOUS_SCENE_POSES[mode]):
        assert np.allclose(p, q, atol=2e-7)


def test_clutter_none_round_is_the_round_before_clutter(tmp_path, scene):
    from bingrasp.picking.clearance import HandShape
    from bingrasp.picking.planners import HighestPointPlanner
    from bingrasp.picking.planning import CameraPlanner
    from bingrasp.sim.gripper import PANDA
    from bingrasp.sim.picking.bench import run_fresh_round

    planner = CameraPlanner(HighestPointPlanner(), AIM_15MM, hand=HandShape.from_gripper(PANDA))
    log = run_fresh_round(PickingConfig(**SMALL), tmp_path, planner, "packed", 0, 7, 4, bins=SceneBins(scene, clutter="none"))
    reasons, end, positions = PREVIOUS_SCENE_ROUND
    assert [a.reason for a in log.attempts] == reasons and log.end_reason == end
    assert np.allclose([a.T_cam_grasp[:3, 3] for a in log.attempts], positions, atol=2e-6)


def _distractor(size=(0.05, 0.03, 0.04)) -> InstanceSpec:
    v, f = shapes.box(size)
    return InstanceSpec(
        instance_id=9, category="distractor", kind="distractor_carton", object_id=None, class_id=5, vertices=v, faces=f,
        T_world_drop=np.eye(4), mass_kg=0.1, friction=0.8, material={"base_color": (0.5, 0.4, 0.3)},
    )  # fmt: skip


@pytest.fixture
def clutter_world(tmp_path, scene):
    """A plan's carrier holding one 5 x 3 x 4 cm distractor at x = -8 cm and one 5 x 3 x 4 cm target box at x = +8 cm."""
    from bingrasp.sim.picking.objects import ObjectSpec

    carrier = sample_carrier(scene.carrier, np.random.default_rng(4))
    world = PlanWorld(PickingConfig(**SMALL, carrier_inner_m=carrier_inner_m(carrier), camera_height_m=0.8), tmp_path, carrier)
    inst = _distractor()
    world.clutter[create_clutter(world.client, inst, make_transform(translation=(-0.08, 0.0, 0.021)), world.clutter_physics)] = inst
    world._create(ObjectSpec("box", primitive="box", size_m=(0.05, 0.03, 0.04), mass_kg=0.1), [0.08, 0.0, 0.021], [0, 0, 0, 1])
    world.settle()
    yield world
    world.close()


def test_a_grasp_on_a_distractor_is_no_success(clutter_world):
    world = clutter_world
    (distractor,) = world.clutter
    outcome = world.grasp(top_down((-0.08, 0.0, 0.025), yaw=np.pi / 2), 0.03)  # closing across its 3 cm side
    assert not outcome.success and outcome.body is None
    assert outcome.held_clutter == (distractor,) and outcome.clutter_between == (distractor,) and outcome.reason == "picked clutter"
    slipped = dataclasses.replace(outcome, held_clutter=())  # closed on it, but it did not come out
    assert slipped.reason == "closed on clutter" and dataclasses.replace(slipped, clutter_between=()).reason == "not between the fingers"
    assert world.clutter == {} and len(world.objects) == 1  # carried out, like a pick; the target stays


def test_a_round_counts_only_the_targets(clutter_world):
    from bingrasp.sim.picking.bench import pick_round

    world = clutter_world
    cfg = world.config

    def oracle(depth, K, rng, workspace):
        # the distractor while there is one, then the target; closing along world y
        body = next(iter(world.clutter), None) or next(iter(world.objects), None)
        if body is None:
            return []
        p = np.array(world.client.getBasePositionAndOrientation(body)[0])
        return [(invert(cfg.T_world_cam) @ top_down(p, yaw=np.pi / 2), 0.03)]

    log = pick_round(world, oracle, "packed", 0, 3)
    assert [a.reason for a in log.attempts] == ["picked clutter", "picked"]
    assert [a.success for a in log.attempts] == [False, True]
    assert log.placed == 1 and log.removed == 1 and log.successes == 1 and log.end_reason == "cleared"


def test_clutter_modes_are_checked(scene):
    with pytest.raises(ValueError, match="clutter 'all'"):
        SceneBins(scene, clutter="all")
    assert SceneBins(scene).describe()["clutter"] == "plan"
    assert SceneBins(scene, clutter="none").describe()["packaging"] == "none"
