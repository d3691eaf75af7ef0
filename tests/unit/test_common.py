"""Shared plain-Python code: frames, seeds, atomic writes and the grasp library reader."""

import json

import numpy as np
import pytest

from bingrasp.common import atomic, frames, seeding
from bingrasp.common.library import GraspLibrary, LibraryError, grasp_arrays
from tests.unit import examples


def random_rotation(rng):
    q = rng.normal(size=4)
    return frames.quat_wxyz_to_matrix(q / np.linalg.norm(q))


def test_invert_and_compose():
    rng = np.random.default_rng(0)
    T_a_b = frames.make_transform(random_rotation(rng), rng.normal(size=3))
    T_b_c = frames.make_transform(random_rotation(rng), rng.normal(size=3))
    T_a_c = T_a_b @ T_b_c
    np.testing.assert_allclose(frames.invert(T_a_c) @ T_a_c, np.eye(4), atol=1e-12)
    p_c = rng.normal(size=(5, 3))
    np.testing.assert_allclose(
        frames.transform_points(T_a_c, p_c), frames.transform_points(T_a_b, frames.transform_points(T_b_c, p_c)), atol=1e-12
    )


def test_quaternion_round_trips_and_orders():
    rng = np.random.default_rng(1)
    for _ in range(20):
        R = random_rotation(rng)
        q = frames.matrix_to_quat_wxyz(R)
        np.testing.assert_allclose(frames.quat_wxyz_to_matrix(q), R, atol=1e-10)
        np.testing.assert_allclose(frames.quat_xyzw_to_wxyz(frames.quat_wxyz_to_xyzw(q)), q)
    # 90 degrees about z
    q = frames.matrix_to_quat_wxyz(np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]]))
    np.testing.assert_allclose(q, [np.sqrt(0.5), 0, 0, np.sqrt(0.5)], atol=1e-12)
    np.testing.assert_allclose(frames.quat_wxyz_to_xyzw(q), [0, 0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-12)


def test_opencv_blender_camera_flip():
    # a point 1 m in front of the camera: OpenCV z = +1, Blender camera z = -1
    p_blender = frames.transform_points(frames.T_BLENDERCAM_OPENCV, [[0.1, 0.2, 1.0]])
    np.testing.assert_allclose(p_blender, [[0.1, -0.2, -1.0]])


def test_projection_lands_on_principal_point():
    K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])
    np.testing.assert_allclose(frames.project_points(K, [[0, 0, 2.0], [0.2, -0.1, 1.0]]), [[320, 240], [420, 190]])


def test_seed_streams_are_stable_and_independent():
    a = seeding.derive_rng(42, "scene", 3).random(4)
    b = seeding.derive_rng(42, "scene", 3).random(4)
    c = seeding.derive_rng(42, "scene", 4).random(4)
    d = seeding.derive_rng(43, "scene", 3).random(4)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c) and not np.allclose(a, d)
    assert seeding.key_to_int("cube") == seeding.key_to_int("cube") != seeding.key_to_int("ring")
    assert 0 <= seeding.derive_int_seed(42, "object", "cube") < 2**32


def test_atomic_write_leaves_no_temporary(tmp_path):
    path = atomic.write_json_atomic(tmp_path / "sub" / "a.json", {"x": 1})
    assert json.loads(path.read_text()) == {"x": 1}
    with pytest.raises(ValueError):
        atomic.write_json_atomic(path, {"x": float("nan")})
    assert json.loads(path.read_text()) == {"x": 1}
    assert [p.name for p in path.parent.iterdir()] == ["a.json"]


def write_library(root, obj=None, index=None):
    obj = obj or examples.grasp_library_object()
    index = index or examples.grasp_library_index()
    (root / "objects").mkdir(parents=True, exist_ok=True)
    (root / "meshes").mkdir(exist_ok=True)
    (root / "meshes" / "cube_40mm.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (root / "objects" / "cube_40mm.json").write_text(json.dumps(obj))
    (root / "index.json").write_text(json.dumps(index))
    return root


def test_library_reader(tmp_path):
    lib = GraspLibrary(write_library(tmp_path))
    assert [e.object_id for e in lib.entries()] == ["cube_40mm"]
    obj = lib.load_object("cube_40mm")
    assert lib.mesh_path(obj) == (tmp_path / "meshes" / "cube_40mm.obj").resolve()
    arrays = grasp_arrays(obj)
    assert arrays.T_obj_grasp.shape == (1, 4, 4) and arrays.contacts.shape == (1, 2, 3)
    np.testing.assert_allclose(arrays.width_m, [0.04])
    with pytest.raises(LibraryError, match="no object 'ring'.*cube_40mm"):
        lib.load_object("ring")


def test_library_reader_errors_name_the_file(tmp_path):
    with pytest.raises(LibraryError, match="does not exist"):
        GraspLibrary(tmp_path / "missing")
    write_library(tmp_path)
    (tmp_path / "objects" / "cube_40mm.json").write_text("{ not json")
    with pytest.raises(LibraryError, match=r"cube_40mm.json: corrupt JSON"):
        GraspLibrary(tmp_path).load_object("cube_40mm")


def test_library_paths_cannot_escape(tmp_path):
    obj = examples.grasp_library_object()
    obj["mesh"]["path"] = "../../etc/passwd"
    write_library(tmp_path, obj=obj)
    lib = GraspLibrary(tmp_path)
    with pytest.raises(LibraryError, match="leaves the library folder"):
        lib.mesh_path(lib.load_object("cube_40mm"))
    index = examples.grasp_library_index()
    index["objects"][0]["file"] = "/etc/passwd"
    write_library(tmp_path, index=index)
    with pytest.raises(LibraryError, match="must be relative"):
        GraspLibrary(tmp_path).load_object("cube_40mm")


def test_unsupported_major_version(tmp_path):
    index = examples.grasp_library_index()
    index["version"] = "2.0"
    write_library(tmp_path, index=index)
    with pytest.raises(LibraryError, match="not supported"):
        GraspLibrary(tmp_path)


def test_atomic_write_uses_normal_permissions(tmp_path):
    import os

    umask = os.umask(0o022)
    try:
        path = atomic.write_text_atomic(tmp_path / "b.txt", "hello")
    finally:
        os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o644


def test_read_toml_errors_name_the_file(tmp_path):
    from bingrasp.common.toml_files import read_toml

    class MyError(ValueError):
        pass

    good = tmp_path / "ok.toml"
    good.write_text("[render]\nsamples = 8\n")
    assert read_toml(good) == {"render": {"samples": 8}}
    with pytest.raises(MyError, match="missing.toml: config file not found"):
        read_toml(tmp_path / "missing.toml", MyError)
    bad = tmp_path / "bad.toml"
    bad.write_text("[render\nsamples = ")
    with pytest.raises(MyError, match="bad.toml: not valid TOML"):
        read_toml(bad, MyError)


def test_obj_parsing():
    from bingrasp.common.obj_format import parse_obj

    v, f = parse_obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1 4/1\nf -4 -3 -2\n")
    assert v.shape == (4, 3)
    assert f.tolist() == [[0, 1, 2], [0, 2, 3], [0, 1, 2]]  # the quad fanned, negative indices from the end
    with pytest.raises(ValueError, match="cube.obj: a face refers to a vertex"):
        parse_obj("v 0 0 0\nf 1 2 3\n", "cube.obj")
    with pytest.raises(ValueError, match="no vertices or faces"):
        parse_obj("# empty\n")
