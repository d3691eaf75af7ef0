"""``python -m bingrasp.dataset rescore``: quality indices applied afterwards to a written dataset."""

import json
import shutil
import sqlite3

import jsonschema
import numpy as np
import pytest

from bingrasp.common import quality_indices as qi
from bingrasp.common import schemas
from bingrasp.common.atomic import write_json_atomic
from bingrasp.common.intervals import wilson_interval
from bingrasp.common.seeding import derive_rng
from bingrasp.dataset.cli import main
from bingrasp.scene.synthetic import LIBRARY_DIR, SyntheticConfig, make_dataset
from bingrasp.scene.synthetic_library import OBJECT_SETS, write_library

CFG = SyntheticConfig(scenes=3, width=96, height=72, seed=5)
HERE = "tests.unit.test_dataset_rescore"


def failure_share(trials, stats):
    """A user index: the share of failed trials."""
    return 1.0 - sum(t["success"] for t in trials) / len(trials)


def too_large(trials, stats):
    return 1.5


def not_a_number(trials, stats):
    return "high"


def _sim_like_grasps(doc: dict, rng) -> None:
    """Trials with load data, stats and quality as sim/trials.py writes them (robustness from the unrounded draws)."""
    for grasp in doc["grasps"]:
        n = int(rng.integers(10, 31))
        mass, force, mu = rng.uniform(0.05, 0.5, n), rng.uniform(5.0, 70.0, n), rng.uniform(0.3, 0.8, n)
        load = mass * 9.81 / (2 * mu * force)
        success = load < rng.uniform(0.02, 0.4)
        if not success.any():
            success[0] = True
        k = int(success.sum())
        robust = qi.robustness(success, load)
        low, high = wilson_interval(k, n, 0.95)
        grasp["trials"] = [
            {
                "success": bool(s),
                "mass_kg": round(m, 6),
                "force_n": round(f, 4),
                "lateral_friction": round(u, 5),
                "failure": None if s else "slipped",
            }
            for s, m, f, u in zip(success, mass, force, mu)
        ]
        grasp["stats"] = {
            "n_trials": n,
            "n_success": k,
            "success_rate": round(k / n, 5),
            "wilson_low": round(low, 5),
            "wilson_high": round(high, 5),
            "confidence": 0.95,
            "robustness": round(robust, 5),
        }
        grasp["quality"] = round(qi.quality(k, n, robust, 0.95), 5)


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    root = tmp_path_factory.mktemp("rescore") / "ds"
    lib = write_library(root / LIBRARY_DIR, derive_rng(1, "library"), OBJECT_SETS["boxes"], seed=1)
    rng = np.random.default_rng(3)
    for path in sorted((lib / "objects").glob("*.json")):
        doc = json.loads(path.read_text())
        _sim_like_grasps(doc, rng)
        schemas.validate(doc, schemas.GRASP_LIBRARY_OBJECT, str(path))
        write_json_atomic(path, doc)
    return make_dataset(root, CFG)


@pytest.fixture
def ds(made, tmp_path):
    return shutil.copytree(made, tmp_path / "ds")


def _annotations(root):
    return {p.parent.name: json.loads(p.read_text()) for p in sorted((root / "scenes").glob("*/annotation.json"))}


def _library(root):
    out = {}
    for path in (root / LIBRARY_DIR / "objects").glob("*.json"):
        doc = json.loads(path.read_text())
        out.update({(doc["object_id"], g["grasp_id"]): g for g in doc["grasps"]})
    return out


def _rescore(root, *args):
    return main(["rescore", str(root), *args])


def _without(doc, field="quality"):
    doc = json.loads(json.dumps(doc))
    doc.pop("quality_index", None)
    for g in doc["grasps"]:
        g.pop(field, None)
    return doc


def test_robust_reproduces_the_stored_quality(ds, capsys):
    before, lib = _annotations(ds), _library(ds)
    assert _rescore(ds, "--index", "robust") == 0
    assert "scenes rescored 3 (0 already current), grasps rescored" in capsys.readouterr().out
    after = _annotations(ds)
    assert after.keys() == before.keys()
    for sid, doc in after.items():
        assert [g["grasp_id"] for g in doc["grasps"]] == [g["grasp_id"] for g in before[sid]["grasps"]]
        for g, old in zip(doc["grasps"], before[sid]["grasps"]):
            assert g["quality"] == old["quality"] == lib[(g["object_id"], g["grasp_id"])]["quality"]
            assert g == old
        assert _without(doc) == _without(before[sid])
        assert doc["quality_index"] == {
            "quality": {"name": "robust", "rescored_at": doc["quality_index"]["quality"]["rescored_at"], "library": "library"}
        }
        schemas.validate(doc, schemas.SCENE_ANNOTATION, sid)
        jsonschema.validate(doc, schemas.load_schema(schemas.SCENE_ANNOTATION))


def test_wilson_is_the_wilson_low_of_the_trial_counts_and_the_index_follows(ds):
    before, lib = _annotations(ds), _library(ds)
    assert _rescore(ds, "--index", "wilson") == 0
    after = _annotations(ds)
    changed = 0
    for sid, doc in after.items():
        for g, old in zip(doc["grasps"], before[sid]["grasps"]):
            stats = lib[(g["object_id"], g["grasp_id"])]["stats"]
            assert g["quality"] == round(wilson_interval(stats["n_success"], stats["n_trials"], 0.95)[0], 5) == stats["wilson_low"]
            changed += g["quality"] != old["quality"]
            assert _without(doc)["grasps"] == _without(before[sid])["grasps"]
        assert doc["quality_index"]["quality"]["name"] == "wilson"
    assert changed > 0
    with sqlite3.connect(ds / "index.sqlite") as conn:
        rows = dict(((s, i), q) for s, i, q in conn.execute("SELECT scene_id, grasp_index, quality FROM grasps"))
    assert rows == {(sid, i): g["quality"] for sid, doc in after.items() for i, g in enumerate(doc["grasps"])}


def test_success_rate_and_a_user_function_into_their_own_fields(ds):
    lib = _library(ds)
    assert _rescore(ds, "--index", "success_rate", "--out-field", "quality_rate") == 0
    assert _rescore(ds, "--index", f"{HERE}:failure_share", "--out-field", "quality_fail") == 0
    for doc in _annotations(ds).values():
        for g in doc["grasps"]:
            stats = lib[(g["object_id"], g["grasp_id"])]["stats"]
            assert g["quality_rate"] == round(stats["n_success"] / stats["n_trials"], 5)
            assert g["quality_fail"] == pytest.approx(1 - stats["n_success"] / stats["n_trials"], abs=1e-12)
            assert g["quality"] == lib[(g["object_id"], g["grasp_id"])]["quality"]  # untouched
        assert doc["quality_index"]["quality_rate"]["name"] == "success_rate"
        assert doc["quality_index"]["quality_fail"]["name"] == f"{HERE}:failure_share"


@pytest.mark.parametrize("function", ["too_large", "not_a_number"])
def test_a_user_function_out_of_range_is_refused_before_anything_is_written(ds, capsys, function):
    before = {p: p.read_bytes() for p in (ds / "scenes").glob("*/annotation.json")}
    assert _rescore(ds, "--index", f"{HERE}:{function}") == 1
    err = capsys.readouterr().err
    assert f"{HERE}:{function}" in err and "grasp box_" in err and "[0, 1]" in err and "nothing was written" in err
    assert {p: p.read_bytes() for p in before} == before


@pytest.mark.parametrize(
    "args, words",
    [
        (["--index", "median"], "not a built-in (robust, wilson, success_rate)"),
        (["--index", "no_such_module_xyz:f"], "cannot import module 'no_such_module_xyz'"),
        (["--index", f"{HERE}:nothing_here"], "has no 'nothing_here'"),
        (["--index", "wilson", "--out-field", "grasp_id"], "--out-field 'grasp_id'"),
    ],
)
def test_bad_arguments_are_refused(ds, capsys, args, words):
    assert _rescore(ds, *args) == 1
    assert words in capsys.readouterr().err


def test_missing_grasp_and_broken_scene_are_reported_the_rest_rescored(ds, capsys):
    scenes = sorted((ds / "scenes").iterdir())
    first = json.loads((scenes[0] / "annotation.json").read_text())
    first["grasps"][0]["grasp_id"] = "g999"
    first["grasps"][1]["object_id"] = "box_unknown"
    write_json_atomic(scenes[0] / "annotation.json", first)
    (scenes[1] / "annotation.json").write_text('{"format": "bingrasp.scene_annotation", "grasps": [')
    broken = (scenes[1] / "annotation.json").read_bytes()
    assert _rescore(ds, "--index", "wilson") == 2
    out, err = capsys.readouterr()
    assert "scenes rescored 2 (0 already current)" in out and "grasps left 2, scenes failed 1" in out
    assert f"{scenes[0].name} {first['grasps'][0]['object_id']}/g999" in err and "box_unknown/" in err
    assert "grasp id not in the library" in err and "object not in the library" in err
    assert f"{scenes[1].name}:" in err and "corrupt JSON" in err
    assert (scenes[1] / "annotation.json").read_bytes() == broken
    doc = json.loads((scenes[0] / "annotation.json").read_text())
    assert doc["grasps"][0] == first["grasps"][0] and doc["grasps"][1] == first["grasps"][1]
    lib = _library(ds)
    assert all(g["quality"] == lib[(g["object_id"], g["grasp_id"])]["stats"]["wilson_low"] for g in doc["grasps"][2:])
    third = json.loads((scenes[2] / "annotation.json").read_text())
    assert third["quality_index"]["quality"]["name"] == "wilson"


def test_a_rerun_changes_nothing(ds, capsys):
    assert _rescore(ds, "--index", "wilson") == 0
    written = {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in (ds / "scenes").glob("*/annotation.json")}
    capsys.readouterr()
    assert _rescore(ds, "--index", "wilson") == 0
    assert "scenes rescored 0 (3 already current)" in capsys.readouterr().out
    assert {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in written} == written


def test_an_interrupted_write_leaves_the_annotation_whole(ds, monkeypatch):
    before = {p: p.read_bytes() for p in (ds / "scenes").glob("*/annotation.json")}

    def interrupted(fd):
        raise KeyboardInterrupt

    monkeypatch.setattr("bingrasp.common.atomic.os.fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        _rescore(ds, "--index", "wilson")
    assert {p: p.read_bytes() for p in before} == before
    assert not [p for p in (ds / "scenes").rglob("*") if p.name.endswith(".tmp")]


def test_robust_keeps_the_stored_quality_where_the_written_robustness_rounds_it_off():
    k, n = 8, 10
    low = wilson_interval(k, n)[0]
    r = next(r for r in np.linspace(0.5, 1.0, 20001) if round(low * round(r, 5), 5) != round(low * r, 5))
    grasp = {
        "trials": [{"success": i < k} for i in range(n)],
        "stats": {"robustness": round(r, 5), "confidence": 0.95},
        "quality": round(low * r, 5),
    }
    assert qi.robust_index(grasp) == grasp["quality"]
    grasp["trials"][0]["success"] = False  # the trials changed: a new value
    assert qi.robust_index(grasp) == round(wilson_interval(k - 1, n)[0] * round(r, 5), 5)
    with pytest.raises(qi.QualityIndexError, match="no stats.robustness"):
        qi.resolve("robust").score({"trials": [{"success": True}], "stats": {}}, "obj/g0")
