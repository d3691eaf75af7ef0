"""End to end: objects in, a valid library out, reruns skip, broken input is reported, workers agree."""

import json
import subprocess
import sys

import numpy as np
import pytest

trimesh = pytest.importorskip("trimesh")
pytest.importorskip("jsonschema")

from bingrasp.common import schemas
from bingrasp.common.library import GraspLibrary, grasp_arrays
from bingrasp.sim.pipeline import ObjectJob, make_jobs, run
from bingrasp.sim.progress import Progress

pytestmark = pytest.mark.pybullet


def _quiet(n):
    import io

    return Progress(n, json_lines=True, stream=io.StringIO())


def test_library_of_builtins_and_a_broken_file(tmp_path, tiny_config):
    broken = tmp_path / "broken.obj"
    broken.write_text("")
    jobs = make_jobs(["builtin:cube", "builtin:pyramid", str(broken)], None, None)
    lib_dir = tmp_path / "lib"
    summary = run(jobs, tiny_config, lib_dir, workers=1, seed=3, progress=_quiet(3))
    assert summary["done"] == ["cube", "pyramid"]
    assert summary["failed"][0]["source"] == str(broken) and summary["failed"][0]["reason"]
    lib = GraspLibrary(lib_dir)
    schemas.validate(lib.index, schemas.GRASP_LIBRARY_INDEX)
    assert lib.index["failed"][0]["source"] == str(broken)
    for entry in lib.entries():
        doc = lib.load_object(entry.object_id)
        schemas.validate(doc, schemas.GRASP_LIBRARY_OBJECT, entry.object_id)
        arrays = grasp_arrays(doc)
        assert len(arrays.grasp_ids) == entry.num_grasps > 0
        assert all(len(g["trials"]) >= 10 for g in doc["grasps"])
        assert np.all(arrays.wilson_low <= arrays.success_rate) and np.all(arrays.success_rate <= arrays.wilson_high)
        assert np.all((arrays.quality >= 0) & (arrays.quality <= arrays.wilson_low + 1e-9))
        assert lib.mesh_path(doc).suffix == ".obj"
        assert doc["seed"] == 3 and doc["skeleton"]["centres"]
    again = run(jobs, tiny_config, lib_dir, workers=1, seed=3, progress=_quiet(3))
    assert again["skipped"] == ["cube", "pyramid"] and again["done"] == []


def test_grasp_past_the_stroke_is_rejected_before_any_trial(tmp_path, tiny_config, monkeypatch):
    big = tmp_path / "big.stl"
    trimesh.creation.box([0.12, 0.12, 0.12]).export(big)  # wider than the 80 mm stroke in every direction
    import bingrasp.sim.pipeline as pipeline

    monkeypatch.setattr(pipeline, "run_task", lambda task: pytest.fail("a trial ran for an ungraspable object"))
    summary = run([ObjectJob("big", str(big))], tiny_config, tmp_path / "lib", progress=_quiet(1))
    assert summary["failed"] and "no feasible grasp candidate" in summary["failed"][0]["reason"]
    assert not (tmp_path / "lib" / "objects" / "big.json").exists()


@pytest.mark.slow
def test_two_workers_give_the_same_trials_as_one(tmp_path, tiny_config):
    jobs = make_jobs(["builtin:cube", "builtin:sphere"], None, None)
    run(jobs, tiny_config, tmp_path / "one", workers=1, seed=5, progress=_quiet(2))
    run(jobs, tiny_config, tmp_path / "two", workers=2, seed=5, progress=_quiet(2))
    for oid in ("cube", "sphere"):
        a = GraspLibrary(tmp_path / "one").load_object(oid)["grasps"]
        b = GraspLibrary(tmp_path / "two").load_object(oid)["grasps"]
        assert [g["grasp_id"] for g in a] == [g["grasp_id"] for g in b]
        assert [[t["success"] for t in g["trials"]] for g in a] == [[t["success"] for t in g["trials"]] for g in b]


def test_cli_progress_json_and_report(tmp_path):
    out = tmp_path / "lib"
    cmd = [
        sys.executable,
        "-m",
        "bingrasp.sim",
        "run",
        "builtin:cube",
        "--out",
        str(out),
        "--preset",
        "quick",
        "--seed",
        "1",
        "--set",
        "candidates.max_candidates=4",
        "--set",
        "trials.max_trials=10",
        "--set",
        "candidates.n_roll=1",
        "--progress-json",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    events = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    assert events[0] == {"event": "start", "objects_total": 1}
    assert any(e["event"] == "object" and e["stage"] == "written" and e["object"] == "cube" for e in events)
    assert events[-1]["event"] == "finished" and events[-1]["objects_done"] == 1
    assert (out / "sim_config.json").is_file()
    rep = subprocess.run(
        [sys.executable, "-m", "bingrasp.sim", "report", str(out)], capture_output=True, text=True, timeout=300, check=False
    )
    assert rep.returncode == 0, rep.stderr[-2000:]
    for name in ("success_cube.png", "success_overall.png", "candidate_rates.png", "candidates.csv", "summary.md"):
        assert (out / "report" / name).stat().st_size > 100
    bad = subprocess.run(
        [sys.executable, "-m", "bingrasp.sim", "run", "--out", str(out), "--set", "trials.min_trials=3"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert bad.returncode == 2 and "at least 10" in bad.stderr
    listing = subprocess.run([sys.executable, "-m", "bingrasp.sim", "builtins"], capture_output=True, text=True, timeout=120, check=True)
    assert "pyramid" in listing.stdout and "ring" in listing.stdout


def test_object_preparation_does_not_depend_on_the_blas_thread_count(tmp_path, tiny_config, monkeypatch):
    """The skeleton, k-means and mass properties round alike on one BLAS thread or several (Ray workers run with
    OMP_NUM_THREADS=1, a plain run with every core): the same candidates, so the same library."""
    from threadpoolctl import threadpool_limits

    from bingrasp.sim import pipeline
    from bingrasp.sim.gripper import write_urdf

    urdf = write_urdf(tiny_config.gripper, tmp_path / "gripper")
    job = make_jobs(["builtin:box"], None, None)[0]

    def prepared(threads: int, folder: str):
        with threadpool_limits(limits=threads):
            status, prep = pipeline.prepare_job(job, tiny_config, tmp_path / folder, tmp_path / folder / "cache", 0, urdf)
        assert status == "ready", prep
        return prep

    one, several = prepared(1, "one"), prepared(4, "several")
    assert len(one.candidates) == len(several.candidates) > 0
    for a, b in zip(one.candidates, several.candidates):  # grasp id, pose, opening and contacts, to the bit
        assert a.grasp_id == b.grasp_id and np.array_equal(a.T_obj_grasp, b.T_obj_grasp) and a.width_m == b.width_m
        assert np.array_equal(a.contact_points, b.contact_points)
    a, b = one.task_base["body"], several.task_base["body"]
    assert np.array_equal(a.T_obj_com, b.T_obj_com) and a.inertia_per_kg == b.inertia_per_kg
