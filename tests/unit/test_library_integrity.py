"""A library write never drops or overwrites an object it did not mean to (issue 18, case 1)."""

import json

import pytest

from bingrasp.common.library import GraspLibrary
from bingrasp.sim import cli
from bingrasp.sim.library_writer import write_index, write_object
from tests.library_fixture import write_cube_library


def _snapshot(root):
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in root.rglob("*") if p.is_file()}


def _library_with_truncated(tmp_path):
    root = write_cube_library(tmp_path / "lib")
    good = (root / "objects" / "cube_40mm.json").read_text()
    (root / "objects" / "ring.json").write_text(good.replace("cube_40mm", "ring")[: len(good) // 2])
    return root


def test_write_index_lists_an_unreadable_object_and_keeps_its_file(tmp_path):
    root = _library_with_truncated(tmp_path)
    before = (root / "objects" / "ring.json").read_bytes()
    written = write_index(root)
    assert written.object_ids == ["cube_40mm"]
    assert [u["file"] for u in written.unreadable] == ["objects/ring.json"]
    assert "corrupt JSON" in written.unreadable[0]["reason"] and "ring.json" in written.unreadable[0]["reason"]
    index = json.loads((root / "index.json").read_text())
    assert index["unreadable"] == written.unreadable
    assert (root / "objects" / "ring.json").read_bytes() == before
    assert [e.object_id for e in GraspLibrary(root).entries()] == ["cube_40mm"]


def test_rewriting_an_unreadable_object_moves_it_aside(tmp_path):
    root = _library_with_truncated(tmp_path)
    before = (root / "objects" / "ring.json").read_bytes()
    doc = json.loads((root / "objects" / "cube_40mm.json").read_text().replace("cube_40mm", "ring"))
    write_object(root, doc)
    assert (root / "objects" / "ring.json.unreadable").read_bytes() == before
    assert json.loads((root / "objects" / "ring.json").read_text())["object_id"] == "ring"
    (root / "objects" / "ring.json").write_text("{cut")
    write_object(root, doc)  # a second bad file goes beside the first, never over it
    assert (root / "objects" / "ring.json.unreadable").read_bytes() == before
    assert (root / "objects" / "ring.json.unreadable2").read_text() == "{cut"


def _fake_run(jobs, cfg, root, **kwargs):
    """Stands in for the PyBullet run: every job complete, the index rebuilt as the real run does."""
    write_index(root)
    return {"done": [], "skipped": [j.object_id for j in jobs], "failed": []}


@pytest.mark.parametrize("strict, code", [(False, 0), (True, 1)])
def test_sim_run_warns_about_unreadable_objects(tmp_path, monkeypatch, capsys, strict, code):
    root = _library_with_truncated(tmp_path)
    monkeypatch.setattr("bingrasp.sim.pipeline.run", _fake_run)
    before = _snapshot(root / "objects")
    argv = ["run", "builtin:cube", "--out", str(root), "--preset", "quick"] + (["--strict"] if strict else [])
    assert cli.main(argv) == code
    err = capsys.readouterr().err
    assert "ring.json cannot be read" in err and "left out of the index" in err and "simulate those objects again" in err
    assert ("--strict makes this an error" in err) is (not strict)
    assert _snapshot(root / "objects") == before


def test_progress_json_ends_with_a_warning_event_the_addon_shows(tmp_path, monkeypatch, capsys):
    from bingrasp.common.sim_process import SimulationStatus, apply_event

    root = _library_with_truncated(tmp_path)
    monkeypatch.setattr("bingrasp.sim.pipeline.run", _fake_run)
    assert cli.main(["run", "builtin:cube", "--out", str(root), "--preset", "quick", "--progress-json"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert lines[-1]["event"] == "warning" and lines[-1]["files"] == ["objects/ring.json"]
    status = SimulationStatus()
    for event in lines:
        apply_event(status, event)
    assert "objects/ring.json" in status.message and "left out of the index" in status.message


def test_sim_run_refuses_an_id_held_by_another_source(tmp_path, monkeypatch, capsys):
    root = write_cube_library(tmp_path / "lib")
    doc = json.loads((root / "objects" / "cube_40mm.json").read_text().replace("cube_40mm", "cube"))
    doc["mesh"]["source"] = "builtin:cube"
    write_object(root, doc)
    write_index(root)
    other = tmp_path / "mine" / "cube.obj"
    other.parent.mkdir()
    other.write_text((root / "meshes" / "cube_40mm.obj").read_text())
    monkeypatch.setattr("bingrasp.sim.pipeline.run", lambda *a, **k: pytest.fail("must not simulate"))
    before = _snapshot(root)
    assert cli.main(["run", str(other), "--out", str(root)]) == 2
    err = capsys.readouterr().err
    assert str(other) in err and "'cube' is already taken" in err and "builtin:cube" in err and "Rename the file" in err
    assert _snapshot(root) == before


def test_sim_run_accepts_the_same_source_again(tmp_path, monkeypatch):
    root = write_cube_library(tmp_path / "lib")
    doc = json.loads((root / "objects" / "cube_40mm.json").read_text().replace("cube_40mm", "cube"))
    doc["mesh"]["source"] = "builtin:cube"
    write_object(root, doc)
    seen = []
    monkeypatch.setattr("bingrasp.sim.pipeline.run", lambda jobs, *a, **k: seen.extend(jobs) or {"done": [], "skipped": [], "failed": []})
    assert cli.main(["run", "builtin:cube", "--out", str(root)]) == 0
    assert [j.object_id for j in seen] == ["cube"]


def test_sim_run_shows_the_mesh_repairs_it_made(tmp_path, monkeypatch, capsys):
    """Repairs were recorded in the object file but never shown: the console summary lists them."""
    root = write_cube_library(tmp_path / "lib")
    doc = json.loads((root / "objects" / "cube_40mm.json").read_text())
    doc["mesh"]["repairs"] = ["merged 12 duplicate vertices", "filled holes with 2 faces"]
    doc["mesh"]["source"] = str(tmp_path / "cube_40mm.obj")

    def run_writing_repairs(jobs, cfg, root, **kwargs):
        write_object(root, doc)
        write_index(root)
        return {"done": ["cube_40mm"], "skipped": [], "failed": []}

    write_object(root, {**doc, "mesh": {**doc["mesh"], "repairs": []}})  # the same source simulated before
    monkeypatch.setattr("bingrasp.sim.pipeline.run", run_writing_repairs)
    (tmp_path / "cube_40mm.obj").write_text((root / "meshes" / "cube_40mm.obj").read_text())
    assert cli.main(["run", str(tmp_path / "cube_40mm.obj"), "--out", str(root)]) == 0
    captured = capsys.readouterr()
    assert "mesh repairs of cube_40mm" in captured.err and "merged 12 duplicate vertices; filled holes with 2 faces" in captured.err
    summary = json.loads(captured.out[captured.out.index("{") :])
    assert summary["repairs"] == {"cube_40mm": doc["mesh"]["repairs"]} and summary["unreadable"] == []


def test_sim_report_names_the_object_files_the_index_left_out(tmp_path, capsys):
    root = _library_with_truncated(tmp_path)
    write_index(root)
    assert cli.main(["report", str(root), "--out", str(tmp_path / "report")]) == 0
    err = capsys.readouterr().err
    assert "ring.json cannot be read, kept but left out of the index: corrupt JSON" in err and "--strict" not in err
