"""benchmarks/compare_picking.py: finished picking runs compared round by round, other bins and bad folders refused."""

import importlib.util
import json
from pathlib import Path

import pytest

path = Path(__file__).resolve().parents[2] / "benchmarks" / "compare_picking.py"
spec = importlib.util.spec_from_file_location("compare_picking", path)
compare_picking = importlib.util.module_from_spec(spec)
spec.loader.exec_module(compare_picking)


def _run(folder: Path, successes: list, bins: str = "classic", planner: str = "ggcnn", sensor: str | None = None) -> str:
    """A results.json of one planner: per mode, 5 placed, 5 attempts and ``successes[i]`` picked in round i."""
    meta = {"bins": bins, "clutter": "none", "seed": 0, "rounds": len(successes), "objects_per_round": 5, "modes": ["pile"]}
    if sensor is not None:
        meta["sensor"] = sensor
    rows = [{"planner": planner, "mode": "pile", "per_round": [[5, 5, s, s] for s in successes]}]
    folder.mkdir(parents=True)
    (folder / "results.json").write_text(json.dumps({"meta": meta, "results": rows}))
    return str(folder)


def test_each_run_is_given_beside_its_difference_to_the_reference(tmp_path):
    ref = compare_picking.read_run("now_s0=" + _run(tmp_path / "a", [5, 5, 0, 0]))
    other = compare_picking.read_run("before_s0=" + _run(tmp_path / "b", [5, 0, 0, 0]))
    lines = compare_picking.compare([ref, other], "ggcnn", "now_s0", "ggcnn")
    assert any("now_s0" in line and " 50.0 /  50.0" in line and "minus" not in line for line in lines)
    before = next(line for line in lines if "before_s0" in line)
    assert " 25.0 /  25.0" in before and "minus reference -25.0" in before  # 5 of 20 against 10 of 20, the same rounds


def test_runs_of_a_group_are_summed_up(tmp_path):
    runs = [compare_picking.read_run(f"before_s{i}=" + _run(tmp_path / str(i), [5 * (i % 2)] * 2)) for i in range(3)]
    lines = compare_picking.compare(runs, "ggcnn", "before_s0", "ggcnn")
    assert any(line.strip().startswith("before (3 runs): success mean 33.3 (range 0.0 to 100.0)") for line in lines)
    assert compare_picking.group_of("quick_s12") == "quick" and compare_picking.group_of("highest") == "highest"


def test_runs_of_other_bins_and_bad_folders_are_refused(tmp_path):
    ref = compare_picking.read_run("a=" + _run(tmp_path / "a", [5, 5]))
    other = compare_picking.read_run("b=" + _run(tmp_path / "b", [5, 5], bins="scene"))
    with pytest.raises(SystemExit, match="other bins"):
        compare_picking.compare([ref, other], "ggcnn", "a", "ggcnn")
    with pytest.raises(SystemExit, match="no highest pile rounds"):
        compare_picking.compare([ref], "highest", "a", "highest")
    with pytest.raises(SystemExit, match="NAME=FOLDER"):
        compare_picking.read_run(str(tmp_path / "a"))
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "results.json").write_text("{")
    with pytest.raises(SystemExit, match="not a finished picking run"):
        compare_picking.read_run(f"x={tmp_path / 'broken'}")


def test_a_baseline_run_can_be_the_reference(tmp_path):
    base = compare_picking.read_run("highest=" + _run(tmp_path / "h", [5, 0], planner="highest"))
    net = compare_picking.read_run("now_s0=" + _run(tmp_path / "n", [5, 5]))
    lines = compare_picking.compare([base, net], "ggcnn", "highest", "highest")
    assert any(line.strip().startswith("highest (highest)") and "50.0 /  50.0" in line for line in lines)
    assert any("now_s0" in line and "minus reference +50.0" in line for line in lines)


def test_runs_that_saw_other_depth_are_refused(tmp_path):
    old = compare_picking.read_run("old=" + _run(tmp_path / "old", [5, 0]))  # written before --sensor: the exact depth
    exact = compare_picking.read_run("exact=" + _run(tmp_path / "exact", [5, 5], sensor="exact depth"))
    lines = compare_picking.compare([old, exact], "ggcnn", "old", "ggcnn")
    assert "depth: exact depth" in lines[0]
    sensed = compare_picking.read_run("d435=" + _run(tmp_path / "d435", [5, 5], sensor="realsense_d435"))
    with pytest.raises(SystemExit, match="sensor differ"):
        compare_picking.compare([exact, sensed], "ggcnn", "exact", "ggcnn")
