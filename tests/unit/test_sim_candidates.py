"""Candidate poses by ray casting: contacts, widths and rejections with known answers."""

import numpy as np
import pytest

trimesh = pytest.importorskip("trimesh")

from bingrasp.sim.candidates import approach_frames, evaluate_poses, generate_candidates
from bingrasp.sim.config import CandidatesConfig
from bingrasp.sim.gripper import PANDA


def pose(R=np.eye(3), t=(0, 0, 0)):
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


# grasp frame: x, y (closing), z (approach); approach from +z world down onto the object
TOP_DOWN = np.column_stack([[1, 0, 0], [0, -1, 0], [0, 0, -1]]).astype(float)
CFG = CandidatesConfig()


def test_face_grasp_on_a_cube_has_exact_contacts_and_width():
    cube = trimesh.creation.box([0.05, 0.05, 0.05])
    res = evaluate_poses(cube, pose(TOP_DOWN, (0.004, 0.003, 0.0)), PANDA, CFG)[0]
    assert res["ok"], res
    assert res["width_m"] == pytest.approx(0.05, abs=1e-4)
    assert res["open_width_m"] == pytest.approx(0.05 + 2 * CFG.clearance_m, abs=1e-4)
    pts, nrm = res["contact_points"], res["contact_normals"]
    assert pts[0][1] == pytest.approx(0.025, abs=1e-4) and pts[1][1] == pytest.approx(-0.025, abs=1e-4)  # y_grasp = -y_world
    np.testing.assert_allclose(nrm[0], [0, 1, 0], atol=1e-6)
    np.testing.assert_allclose(nrm[1], [0, -1, 0], atol=1e-6)
    assert res["antipodal_angle_rad"] == pytest.approx(0.0, abs=1e-6)
    assert res["T_obj_grasp"][1, 3] == pytest.approx(0.0, abs=1e-4)  # re-centred between the contacts


def test_grasp_wider_than_the_stroke_is_rejected():
    box = trimesh.creation.box([0.1, 0.1, 0.03])  # 100 mm across, stroke 80 mm
    res = evaluate_poses(box, pose(TOP_DOWN), PANDA, CFG)[0]
    assert not res["ok"] and res["reason"] == "inside"
    # the same box closed across its 30 mm side (approach along x) is fine
    side = np.column_stack([[0, 1, 0], [0, 0, 1], [1, 0, 0]]).astype(float)
    res = evaluate_poses(box, pose(side, (-0.05 + 0.015, 0, 0)), PANDA, CFG)[0]  # hand on the -x side
    assert res["ok"] and res["width_m"] == pytest.approx(0.03, abs=1e-4)


def test_palm_collision_when_the_object_is_too_deep():
    bar = trimesh.creation.box([0.03, 0.03, 0.2])  # 200 mm tall: the palm would hit its top
    res = evaluate_poses(bar, pose(TOP_DOWN, (0, 0, 0)), PANDA, CFG)[0]
    assert not res["ok"] and res["reason"] == "palm_collision"
    top = pose(TOP_DOWN, (0, 0, 0.1 - 0.01))  # pads near the top end: the palm clears
    assert evaluate_poses(bar, top, PANDA, CFG)[0]["ok"]


def test_no_contact_beside_the_object():
    cube = trimesh.creation.box([0.05, 0.05, 0.05])
    res = evaluate_poses(cube, pose(TOP_DOWN, (0.1, 0, 0)), PANDA, CFG)[0]
    assert not res["ok"] and res["reason"] == "no_contact"


def test_pyramid_slanted_faces_have_slanted_normals():
    side, height = 0.06, 0.04  # low enough for the palm to clear it from above
    pyr = trimesh.creation.cone(radius=side / np.sqrt(2), height=height, sections=4)
    pyr.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 4, [0, 0, 1]))
    # closing along x across two slanted faces, pads high on the pyramid (top-down approach)
    R = np.column_stack([[0, 1, 0], [1, 0, 0], [0, 0, -1]]).astype(float)
    res = evaluate_poses(pyr, pose(R, (0, 0, 0.022)), PANDA, CFG)[0]
    assert res["ok"], res
    assert res["antipodal_angle_rad"] == pytest.approx(np.arctan(side / 2 / height), abs=0.02)  # faces lean 36.9 deg
    # pads low, reaching past the base: they press on the two parallel base edges
    res = evaluate_poses(pyr, pose(R, (0, 0, 0.004)), PANDA, CFG)[0]
    assert res["ok"], res
    assert res["antipodal_angle_rad"] < np.radians(1)
    assert res["width_m"] == pytest.approx(side, abs=0.002)
    # the built-in pyramid is 60 mm tall: from above, its apex reaches the palm
    assert evaluate_poses(pyr.copy().apply_scale([1, 1, 1.5]), pose(R, (0, 0, 0.004)), PANDA, CFG)[0]["reason"] == "palm_collision"


def test_directions_and_stable_ids():
    frames = approach_frames(12, 7, 4)
    assert len(frames) == (12 * 5 + 2) * 4
    for _, _, _, _, R in frames:
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
        assert np.linalg.det(R) == pytest.approx(1.0)
    cube = trimesh.creation.box([0.05, 0.05, 0.05])
    cfg = CandidatesConfig(n_azimuth=6, n_elevation=3, n_roll=2, max_candidates=10, stable_poses=0)
    a, stats = generate_candidates(cube, np.zeros((1, 3)), PANDA, cfg, np.random.default_rng(3))
    b, _ = generate_candidates(cube, np.zeros((1, 3)), PANDA, cfg, np.random.default_rng(3))
    assert [c.grasp_id for c in a] == [c.grasp_id for c in b] and len(a) == 10
    assert stats["feasible"] >= 10 and stats["kept"] == 10
    assert all(0 < c.width_m <= PANDA.stroke_m for c in a)


def test_top_down_approaches_in_each_resting_pose():
    from bingrasp.sim.candidates import stable_pose_frames, stable_up_directions

    cube = trimesh.creation.box([0.05, 0.05, 0.05])
    ups = stable_up_directions(cube, 0.9, 8)
    assert len(ups) == 6  # six equally likely faces: all needed to reach 90 %
    assert sum(p for p, _ in ups) == pytest.approx(1.0, abs=0.01)
    axes = {tuple(np.round(u).astype(int)) for _, u in ups}
    assert axes == {(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)}
    cfg = CandidatesConfig(stable_rolls=3)
    frames = stable_pose_frames(cube, cfg)
    assert len(frames) == 6 * 3
    for _, _, _, _, R in frames:
        assert any(np.allclose(R[:, 2], -u, atol=1e-6) for _, u in ups)  # approach straight down onto the top
    # a cone rests on its base far more often than on any one line of its side: its first
    # approach comes from above the tip, along the axis
    cone = trimesh.creation.cone(radius=0.03, height=0.05)
    (p0, up0), *_ = stable_up_directions(cone, 0.9, 8)
    assert p0 > 0.2 and np.allclose(up0, [0, 0, 1], atol=1e-6)
    grasps, stats = generate_candidates(
        cube,
        np.zeros((1, 3)),
        PANDA,
        CandidatesConfig(n_azimuth=4, n_elevation=3, n_roll=1, stable_rolls=2, max_stable_candidates=5),
        np.random.default_rng(0),
    )
    stable = [g for g in grasps if "-s" in g.grasp_id]
    assert len(stable) == stats["kept_stable_pose"] == 5
    assert all(g.grasp_id.startswith("c00-s") and 0.049 < g.width_m < 0.051 for g in stable)
