"""Procedural objects: watertight, graspable by the Panda, seeded, every family distinct."""

import numpy as np
import pytest

trimesh = pytest.importorskip("trimesh")

from bingrasp.sim import procedural  # noqa: E402


@pytest.fixture(scope="module")
def objects():
    return procedural.object_set(2 * len(procedural.FAMILIES), seed=7)


def test_every_family_is_watertight_single_part_and_fits_the_hand(objects):
    assert {o.family for o in objects} == set(procedural.FAMILIES)
    for o in objects:
        assert o.mesh.is_watertight and o.mesh.volume > 0, o.object_id
        assert len(o.mesh.split(only_watertight=False)) == 1, o.object_id
        extents = np.sort(o.mesh.extents)
        assert extents[0] <= procedural.MAX_GRASP_WIDTH_M + 1e-9, (o.object_id, extents)  # one way across fits the stroke
        assert 0.03 <= extents[2] <= 0.25, (o.object_id, extents)  # a bin's part, not a crumb or a crate
        np.testing.assert_allclose(o.mesh.bounds.mean(axis=0), 0.0, atol=1e-9)


def test_same_seed_same_set_and_a_larger_set_starts_with_the_smaller(objects):
    again = procedural.object_set(len(procedural.FAMILIES), seed=7)
    for a, b in zip(again, objects):
        assert a.object_id == b.object_id and np.array_equal(a.mesh.vertices, b.mesh.vertices)
    other = procedural.object_set(len(procedural.FAMILIES), seed=8)
    assert not np.allclose(other[0].mesh.extents, objects[0].mesh.extents)


def test_shapes_differ_within_a_family(objects):
    boxes = [np.sort(o.mesh.extents) for o in objects if o.family == "box"]
    assert len(boxes) == 2 and not np.allclose(boxes[0], boxes[1])


def test_written_set_round_trips_and_rewrites_nothing_unchanged(tmp_path):
    paths = procedural.write_object_set(tmp_path, 3, seed=1)
    mtimes = [p.stat().st_mtime_ns for p in paths]
    back = trimesh.load(paths[0], force="mesh")
    assert back.is_watertight
    assert procedural.write_object_set(tmp_path, 3, seed=1) == paths
    assert [p.stat().st_mtime_ns for p in paths] == mtimes
    assert (tmp_path / "objects.json").is_file()


def test_bad_requests_name_the_fix():
    with pytest.raises(ValueError, match="choose one of"):
        procedural.generate("teapot", np.random.default_rng(0))
    with pytest.raises(ValueError, match="at least 1"):
        procedural.object_set(0, seed=0)


def test_procedural_spec_on_the_sim_command_line():
    pytest.importorskip("pybullet")
    from bingrasp.sim.meshes import MeshError
    from bingrasp.sim.pipeline import make_jobs

    jobs = make_jobs(["procedural:3@5", "builtin:cube"], None, None)
    assert [j.object_id for j in jobs] == ["proc_box_000", "proc_blister_001", "proc_bottle_002", "cube"]
    assert jobs[2].source == "procedural:5:2"
    assert np.array_equal(procedural.object_at(5, 2).mesh.vertices, procedural.object_set(3, 5)[2].mesh.vertices)
    for bad in ("procedural:x", "procedural:0", "procedural:3@-1"):
        with pytest.raises(MeshError, match="procedural:N"):
            make_jobs([bad], None, None)
