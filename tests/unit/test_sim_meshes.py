"""Mesh input: units, validation messages, safe repairs, URDF and built-ins."""

import numpy as np
import pytest

trimesh = pytest.importorskip("trimesh")

from bingrasp.sim.builtins import BUILTINS, builtin_mesh
from bingrasp.sim.config import ObjectsConfig
from bingrasp.sim.meshes import MeshError, load_object_mesh

CFG = ObjectsConfig()
STROKE = 0.08


def test_unit_mm_scales_to_metres(tmp_path):
    path = tmp_path / "cube_mm.stl"
    trimesh.creation.box([50, 50, 50]).export(path)
    obj = load_object_mesh(path, CFG, STROKE, unit="mm")
    np.testing.assert_allclose(obj.mesh.extents, [0.05] * 3)
    assert obj.scale_to_m == 0.001 and obj.watertight
    with pytest.raises(MeshError, match="far too large.*--unit"):
        load_object_mesh(path, CFG, STROKE, unit="m")


def test_invalid_meshes_are_refused_with_a_reason(tmp_path):
    flat = trimesh.Trimesh([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0], [0.05, 0.05, 0]], [[0, 1, 2], [1, 3, 2]])
    flat.export(tmp_path / "flat.ply")
    with pytest.raises(MeshError, match="zero volume"):
        load_object_mesh(tmp_path / "flat.ply", CFG, STROKE)
    (tmp_path / "garbage.obj").write_text("this is not an obj file\n")
    with pytest.raises(MeshError, match="garbage.obj"):
        load_object_mesh(tmp_path / "garbage.obj", CFG, STROKE)
    (tmp_path / "nan.obj").write_text("v 0 0 0\nv nan 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 2 4\nf 2 3 4\n")
    with pytest.raises(MeshError, match="NaN|empty|unreadable"):
        load_object_mesh(tmp_path / "nan.obj", CFG, STROKE)
    with pytest.raises(MeshError, match="not found"):
        load_object_mesh(tmp_path / "missing.obj", CFG, STROKE)
    (tmp_path / "x.xyz").write_text("1 2 3")
    with pytest.raises(MeshError, match="unsupported"):
        load_object_mesh(tmp_path / "x.xyz", CFG, STROKE)


def test_open_mesh_is_repaired_or_handled(tmp_path):
    box = trimesh.creation.box([0.05, 0.04, 0.03])
    box.update_faces(np.arange(len(box.faces)) != 0)  # one triangle missing: a small hole
    soup = trimesh.Trimesh(box.vertices[box.faces].reshape(-1, 3), np.arange(len(box.faces) * 3).reshape(-1, 3), process=False)
    soup.export(tmp_path / "open.obj")
    obj = load_object_mesh(tmp_path / "open.obj", CFG, STROKE)
    assert any("merged" in r for r in obj.repairs)
    assert obj.watertight and any("filled" in r for r in obj.repairs)
    assert obj.volume_m3() == pytest.approx(0.05 * 0.04 * 0.03, rel=1e-6)


def test_urdf_and_builtins():
    assert {"cube", "pyramid", "ring", "cylinder", "box", "sphere", "duck", "random_000"} <= set(BUILTINS)
    m = builtin_mesh("random_000")  # pybullet_data URDF with a scaled OBJ
    assert 0.02 < m.extents.max() < 0.2
    assert builtin_mesh("pyramid").extents == pytest.approx([0.06, 0.06, 0.06], abs=1e-9)
