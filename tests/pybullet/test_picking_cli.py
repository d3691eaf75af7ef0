"""``python -m bingrasp.picking bench`` end to end with the baselines on a small camera."""

import json

from bingrasp.picking.cli import main


def test_bench_writes_figures_and_outcomes(tmp_path):
    out = tmp_path / "picking"
    rc = main(
        [
            "bench",
            "--planners",
            "highest",
            "highest+clearance",
            "--modes",
            "packed",
            "--rounds",
            "2",
            "--objects",
            "3",
            "--intrinsics",
            "228.5,228.5,160,120,320,240",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    doc = json.loads((out / "results.json").read_text())
    rows = {(r["planner"], r["mode"]): r for r in doc["results"]}
    assert set(rows) == {("highest", "packed"), ("highest+clearance", "packed")}
    for row in rows.values():
        outcomes = row["outcomes"]
        attempts = sum(v for k, v in outcomes.items() if not k.startswith("round ended"))
        assert attempts == row["attempts"]
        assert sum(v for k, v in outcomes.items() if k.startswith("round ended")) == 2  # one ending per round
        assert row["attempts"] > 0 and outcomes.get("picked", 0) == round(row["success_pct"] * row["attempts"] / 100)
    text = (out / "results.md").read_text()
    assert "What happened to the attempts" in text and "highest+clearance" in text
    assert doc["meta"]["sensor"] == "exact depth" and "Depth: exact" in text


def test_bench_reads_the_depth_as_the_named_sensor_does(tmp_path):
    import pytest

    args = ["bench", "--planners", "highest", "--modes", "pile", "--rounds", "1", "--objects", "2"]
    args += ["--intrinsics", "228.5,228.5,160,120,320,240", "--sensor", "realsense_d435", "--out", str(tmp_path / "p")]
    assert main(args) == 0
    doc = json.loads((tmp_path / "p" / "results.json").read_text())
    assert doc["meta"]["sensor"] == "realsense_d435"
    assert "Depth: as the realsense_d435 sensor model reads it" in (tmp_path / "p" / "results.md").read_text()
    with pytest.raises(SystemExit):
        main(args[:-4] + ["--sensor", "kinect_v9", "--out", str(tmp_path / "q")])


def test_rounds_shared_by_two_workers_give_the_same_figures(tmp_path):
    """Every round is a world of its own, fixed by (seed, mode, round): two worker processes, the same results and picture."""

    def run(workers: int) -> dict:
        out = tmp_path / f"workers{workers}"
        argv = ["bench", "--planners", "random", "highest+clearance", "--rounds", "2", "--objects", "3", "--seed", "3"]
        argv += ["--intrinsics", "228.5,228.5,160,120,320,240", "--workers", str(workers), "--out", str(out)]
        assert main(argv) == 0
        doc = json.loads((out / "results.json").read_text())
        assert doc["meta"]["workers"] == workers
        rows = [{k: v for k, v in row.items() if k != "seconds_per_round"} for row in doc["results"]]
        return {"rows": rows, "picture": (out / "attempts.png").read_bytes()}

    one, two = run(1), run(2)
    assert one["rows"] == two["rows"] and len(one["rows"]) == 4
    assert sum(r["attempts"] for r in one["rows"]) > 0
    assert one["picture"] == two["picture"]
