"""The success criterion on cases whose answer is known."""

import numpy as np
import pytest

from bingrasp.sim.config import build_config
from bingrasp.sim.parameters import TrialParams

pytestmark = pytest.mark.pybullet

TOP_DOWN = np.eye(4)
TOP_DOWN[:3, :3] = np.column_stack([[1, 0, 0], [0, -1, 0], [0, 0, -1]])


def params(mass, force, friction, error=(0,) * 6):
    return TrialParams(mass_kg=mass, force_n=force, lateral_friction=friction, spinning_friction=0.001, pose_error=tuple(error))


def test_centred_grasp_on_a_light_cube_holds(cube_world):
    rng = np.random.default_rng(0)
    for _ in range(5):  # with the gripper's pose error as well
        err = np.concatenate([rng.uniform(-0.002, 0.002, 3), rng.uniform(-0.035, 0.035, 3)])
        out = cube_world.run_trial(TOP_DOWN, 0.066, 0.05, params(0.1, 30.0, 0.6, err))
        assert out.success, out
    assert np.linalg.norm(cube_world.object_in_grasp_frame()) < 0.01  # still centred between the pads


def test_near_zero_friction_on_a_heavy_cube_drops(cube_world):
    out = cube_world.run_trial(TOP_DOWN, 0.066, 0.05, params(1.0, 20.0, 0.02))
    assert not out.success and out.failure.startswith("dropped")
    # and the same cube with good friction holds: the friction decided, not chance
    assert cube_world.run_trial(TOP_DOWN, 0.066, 0.05, params(1.0, 20.0, 0.8)).success


def test_slip_limit_of_force_and_friction(cube_world):
    # weight plus shake needs about m (g + a) / (2 mu) of grip force: 0.3 kg, mu 0.3 -> about 8 N
    weak = cube_world.run_trial(TOP_DOWN, 0.066, 0.05, params(0.3, 3.0, 0.3))
    strong = cube_world.run_trial(TOP_DOWN, 0.066, 0.05, params(0.3, 40.0, 0.3))
    assert not weak.success and strong.success


def test_trial_outcomes_are_repeatable(cube_world):
    p = params(0.2, 12.0, 0.4, (0.001, -0.001, 0.0, 0.01, 0.0, -0.02))
    first = [cube_world.run_trial(TOP_DOWN, 0.066, 0.05, p) for _ in range(3)]
    assert len({(o.success, o.failure) for o in first}) == 1  # reset, not reloaded, and nothing carries over


def test_grip_force_equals_the_trial_force_after_the_rate_changes(cube_world, monkeypatch):
    # PyBullet turns force limits into impulses with the time step current when they are set;
    # the pads must still press with the trial's force once the lift runs at the coarse rate
    forces = []
    world = cube_world
    original = world._step

    def record(squeeze_n):
        original(squeeze_n)
        if world._hz == world.physics.hz:
            forces.append(sum(cp[9] for cp in world.client.getContactPoints(world.hand, world.obj, 0, -1)))

    monkeypatch.setattr(world, "_step", record)
    assert world.run_trial(TOP_DOWN, 0.066, 0.05, params(0.05, 25.0, 0.8)).success
    assert world.physics.close_hz > world.physics.hz and len(forces) > 10
    assert np.median(forces) == pytest.approx(25.0, rel=0.05)


def test_the_hand_follows_its_path_at_the_coarse_rates(cube_world, monkeypatch):
    # driven by its constraint alone the hand trailed the lift by up to 29 mm at 60 Hz, so the shake
    # was gentler than configured; it must stay on the commanded path while it holds a cube
    world = cube_world
    errors, targets = [], []
    set_target, step = world._set_hand_target, world._step

    def record_target(position, orientation):
        targets.append(np.asarray(position))
        set_target(position, orientation)

    def record_step(squeeze_n):
        step(squeeze_n)
        if world._hz < world.physics.close_hz:
            errors.append(np.linalg.norm(np.asarray(world.client.getBasePositionAndOrientation(world.hand)[0]) - targets[-1]))

    monkeypatch.setattr(world, "_set_hand_target", record_target)
    monkeypatch.setattr(world, "_step", record_step)
    assert world.run_trial(TOP_DOWN, 0.066, 0.05, params(0.2, 30.0, 0.6)).success
    assert world.physics.hz == 60.0 and len(errors) > 40
    assert max(errors) < 0.002


def test_lift_rate_steps_down_from_the_closing_rate():
    from bingrasp.sim.config import TrialPhysicsConfig
    from bingrasp.sim.world import lift_rate

    ph = TrialPhysicsConfig(hz=60.0, close_hz=240.0, rate_transition_s=0.05)
    assert [lift_rate(ph, 240.0, t) for t in (0.0, 0.049, 0.05, 0.099, 0.1, 1.0)] == [240, 240, 120, 120, 60, 60]
    assert lift_rate(TrialPhysicsConfig(hz=240.0, close_hz=240.0), 240.0, 0.5) == 240.0
    assert [lift_rate(TrialPhysicsConfig(hz=80.0, rate_transition_s=0.05), 240.0, t) for t in (0.0, 0.05, 0.1, 1.0)] == [240, 120, 80, 80]
    assert lift_rate(TrialPhysicsConfig(hz=60.0, rate_transition_s=0.0), 240.0, 0.0) == 60.0
    # the shake runs at least at shake_rate_hz, the hold after it at hz again
    ph = TrialPhysicsConfig(hz=60.0, shake_rate_hz=120.0)
    shake_end = ph.lift_s + ph.shake_cycles / ph.shake_hz
    assert [lift_rate(ph, 240.0, t) for t in (ph.lift_s - 0.01, ph.lift_s, shake_end - 0.01, shake_end)] == [60, 120, 120, 60]


def test_lift_schedule_covers_the_whole_path_once():
    from bingrasp.sim.config import TrialPhysicsConfig
    from bingrasp.sim.world import lift_schedule

    ph = TrialPhysicsConfig(hz=60.0, close_hz=240.0, rate_transition_s=0.06)
    steps = lift_schedule(ph, 240.0)
    total = ph.lift_s + ph.shake_cycles / ph.shake_hz + ph.hold_s
    assert total <= sum(1.0 / hz for hz, *_ in steps) < total + 1.0 / ph.hz  # to the end, at most one step beyond
    assert [hz for hz, *_ in steps[:23]] == [240.0] * 15 + [120.0] * 7 + [60.0]  # a step starting before 0.06 s stays fine
    assert steps[-1][1] == "hold" and steps[-1][2] == pytest.approx((0.0, 0.0, ph.lift_m))
    assert [p for _, p, *_ in steps].index("shake") > 0


def test_hand_path_lifts_shakes_and_holds():
    from bingrasp.sim.config import TrialPhysicsConfig
    from bingrasp.sim.world import hand_path

    ph = TrialPhysicsConfig()
    assert hand_path(ph, 0.0)[0] == "lift" and hand_path(ph, 0.0)[1] == pytest.approx([0, 0, 0])
    phase, end_of_lift = hand_path(ph, ph.lift_s)
    assert phase == "lift" and end_of_lift == pytest.approx([0, 0, ph.lift_m])
    phase, quarter = hand_path(ph, ph.lift_s + 0.25 / ph.shake_hz)
    assert phase == "shake" and quarter[0] == pytest.approx(ph.shake_amplitude_m)
    assert hand_path(ph, 10.0) == ("hold", pytest.approx([0, 0, ph.lift_m]))


def test_a_trial_does_not_depend_on_the_trials_before_it(tmp_path):
    # pybullet_data's random_urdfs/000 (five convex parts): contact caches of such bodies used to
    # carry over from one trial to the next and change its outcome now and then
    from bingrasp.sim.candidates import generate_candidates
    from bingrasp.sim.decompose import convex_parts
    from bingrasp.sim.gripper import write_urdf
    from bingrasp.sim.parameters import derive_intervals, sample_params
    from bingrasp.sim.pipeline import ObjectJob, load_job_mesh, mass_properties
    from bingrasp.sim.world import GraspWorld, ObjectBody

    cfg = build_config("full")
    obj = load_job_mesh(ObjectJob("random_000", "builtin:random_000"), cfg)
    parts = convex_parts(obj.mesh, cfg.objects, tmp_path / "cache")
    assert len(parts) > 1
    T_com, inertia, radius = mass_properties(obj)
    world = GraspWorld(cfg.gripper, cfg.physics, write_urdf(cfg.gripper, tmp_path))
    world.load_object(ObjectBody("random_000", tuple(str(p) for p in parts), T_com, inertia, radius))
    cands, _ = generate_candidates(obj.mesh, T_com[None, :3, 3], cfg.gripper, cfg.candidates, np.random.default_rng(0))
    draws = sample_params(derive_intervals(obj.volume_m3(), cfg.gripper, cfg.trials), np.random.default_rng(0), 40)
    trials = [((c.T_obj_grasp, c.open_width_m, c.width_m), p) for c, p in zip(cands * 40, draws)]

    def final_pose(*runs):
        for (T, open_w, w), p in runs:
            world.run_trial(T, open_w, w, p)
        return np.concatenate([np.ravel(v) for v in world.client.getBasePositionAndOrientation(world.obj)])

    for i in range(0, 40, 2):
        a, b = trials[i], trials[i + 1]
        assert np.array_equal(final_pose(a), final_pose(b, a)), i  # bit for bit
    world.close()
