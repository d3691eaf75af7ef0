"""The library writer validates against the schemas and reads back through common/library.py."""

import json

import numpy as np
import pytest

trimesh = pytest.importorskip("trimesh")
pytest.importorskip("jsonschema")

from bingrasp.common import schemas
from bingrasp.common.library import GraspLibrary, LibraryError, grasp_arrays
from bingrasp.sim.candidates import Candidate
from bingrasp.sim.config import SimConfig
from bingrasp.sim.gripper import PANDA
from bingrasp.sim.library_writer import grasp_record, write_index, write_mesh_copy, write_object
from bingrasp.sim.parameters import derive_intervals, sample_params


def _candidate(i):
    T = np.eye(4)
    T[0, 3] = 0.001 * i
    return Candidate(
        grasp_id=f"c00-e00-a{i:02d}-r00",
        centre_index=0,
        azimuth_rad=0.1 * i,
        elevation_rad=0.0,
        roll_rad=0.0,
        depth_offset_m=0.0,
        T_obj_grasp=T,
        width_m=0.05,
        open_width_m=0.066,
        contact_points=np.array([[0, -0.025, 0], [0, 0.025, 0]]),
        contact_normals=np.array([[0, -1.0, 0], [0, 1.0, 0]]),
        antipodal_angle_rad=0.0,
    )


def _doc(root, mesh):
    cfg = SimConfig()
    rel, sha = write_mesh_copy(root, "cube", mesh)
    intervals = derive_intervals(float(mesh.volume), PANDA, cfg.trials)
    rng = np.random.default_rng(0)
    grasps = []
    for i in range(3):
        trials = [
            dict(p.to_dict(), success=bool(k % 3), failure=None if k % 3 else "dropped_lift")
            for k, p in enumerate(sample_params(intervals, rng, 10))
        ]
        k = sum(t["success"] for t in trials)
        stats = {
            "n_trials": 10,
            "n_success": k,
            "success_rate": k / 10,
            "wilson_low": 0.3,
            "wilson_high": 0.9,
            "confidence": 0.95,
            "robustness": 0.9,
        }
        grasps.append(grasp_record(_candidate(i), trials, stats, 0.27))
    return {
        "format": "bingrasp.grasp_library_object",
        "version": "1.0",
        "object_id": "cube",
        "name": "cube",
        "mesh": {"path": rel, "sha256": sha, "unit": "m", "scale_to_m": 1.0, "source": "builtin:cube", "collision_parts": 1},
        "gripper": PANDA.library_dict(),
        "skeleton": {"points": [[0, 0, 0], [0.001, 0, 0]], "centres": [[0, 0, 0]]},
        "parameters": intervals.to_dict(),
        "seed": 7,
        "grasps": grasps,
        "summary": {},
    }


def test_written_library_is_valid_and_reads_back(tmp_path):
    mesh = trimesh.creation.box([0.05, 0.05, 0.05])
    doc = _doc(tmp_path, mesh)
    write_object(tmp_path, doc)
    write_index(tmp_path, [{"source": "/x/broken.obj", "reason": "empty"}])
    index = json.loads((tmp_path / "index.json").read_text())
    schemas.validate(index, schemas.GRASP_LIBRARY_INDEX)
    lib = GraspLibrary(tmp_path)
    assert [e.object_id for e in lib.entries()] == ["cube"]
    assert lib.entries()[0].num_grasps == 3 and lib.entries()[0].mean_quality == pytest.approx(0.27)
    obj = lib.load_object("cube")
    schemas.validate(obj, schemas.GRASP_LIBRARY_OBJECT)
    arrays = grasp_arrays(obj)
    assert arrays.T_obj_grasp.shape == (3, 4, 4) and arrays.contacts.shape == (3, 2, 3)
    assert arrays.T_obj_grasp[2, 0, 3] == pytest.approx(0.002)
    copy = trimesh.load(lib.mesh_path(obj), force="mesh")
    np.testing.assert_allclose(copy.extents, [0.05, 0.05, 0.05], atol=1e-6)  # metres
    assert index["failed"] == [{"source": "/x/broken.obj", "reason": "empty"}]


def test_writer_refuses_an_invalid_document(tmp_path):
    doc = _doc(tmp_path, trimesh.creation.box([0.05, 0.05, 0.05]))
    doc["grasps"][0]["quality"] = 1.5
    with pytest.raises(schemas.SchemaError, match="quality"):
        write_object(tmp_path, doc)
    assert not (tmp_path / "objects" / "cube.json").exists()


def test_reader_rejects_a_corrupt_object_file(tmp_path):
    doc = _doc(tmp_path, trimesh.creation.box([0.05, 0.05, 0.05]))
    write_object(tmp_path, doc)
    write_index(tmp_path)
    (tmp_path / "objects" / "cube.json").write_text("{not json")
    with pytest.raises(LibraryError, match="corrupt JSON"):
        GraspLibrary(tmp_path).load_object("cube")
