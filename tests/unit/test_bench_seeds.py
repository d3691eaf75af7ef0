"""benchmarks/bench_seeds.py: finished steps in its work folder are reused, and each network is compared round by round."""

import importlib.util
import json
from pathlib import Path

path = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_seeds.py"
spec = importlib.util.spec_from_file_location("bench_seeds", path)
bench_seeds = importlib.util.module_from_spec(spec)
spec.loader.exec_module(bench_seeds)


def _results(folder: Path, seed: int, rounds: int, per_planner: dict) -> None:
    """A picking results.json: ``per_planner[(planner, mode)] = successes per round`` (5 placed, 5 attempts a round)."""
    rows = [
        {"planner": p, "mode": m, "per_round": [[5, 5, s, s] for s in successes]}
        for (p, m), successes in per_planner.items()
        if len(successes) == rounds
    ]
    folder.mkdir(parents=True)
    (folder / "results.json").write_text(json.dumps({"meta": {"seed": seed, "rounds": rounds}, "results": rows}))


def test_finished_runs_are_reused_and_counted(tmp_path, capsys):
    dataset, work, real = tmp_path / "ds", tmp_path / "work", tmp_path / "real"
    dataset.mkdir()
    (dataset / "dataset.json").write_text("{}")
    real.mkdir()
    good, bad = [4, 5, 4], [1, 2, 1]
    _results(
        work / "baselines" / "demo_scenes",
        0,
        3,
        {("highest", m): [2, 3, 2] for m in ("pile", "packed")} | {("highest+clearance", m): [3, 3, 3] for m in ("pile", "packed")},
    )
    _results(work / "baselines" / "fresh", 100, 3, {("highest", m): [3, 3, 3] for m in ("pile", "packed")})
    run = work / "fp32_s0"
    (run / "model").mkdir(parents=True)
    (run / "model" / "model.json").write_text("{}")
    (run / "real.json").write_text(json.dumps({"images": 10, "top1": {"object": 9}}))
    _results(
        run / "demo_scenes",
        0,
        3,
        {("ggcnn", "pile"): good, ("ggcnn", "packed"): bad} | {("ggcnn+clearance", m): good for m in ("pile", "packed")},
    )
    _results(run / "fresh", 100, 3, {("ggcnn", m): good for m in ("pile", "packed")})
    argv = ["--dataset", str(dataset), "--work", str(work), "--seeds", "0", "--precisions", "fp32", "--rounds", "3"]
    assert bench_seeds.main(argv + ["--fresh-rounds", "3", "--real-depth", str(real)]) == 0
    out = capsys.readouterr().out
    assert "real depth top-1 on the object 9 of 10" in out
    assert "ahead of its baseline in 5 of 6 comparisons" in out  # all but the demo's packed scenes, alone
    assert "packed -20.0" in out and "pile +40.0" in out  # (1+2+1 - 2-3-2) / 15 and (4+5+4 - 2-3-2) / 15


def test_a_run_of_other_rounds_is_refused(tmp_path):
    dataset, work = tmp_path / "ds", tmp_path / "work"
    dataset.mkdir()
    (dataset / "dataset.json").write_text("{}")
    _results(work / "baselines" / "demo_scenes", 0, 4, {("highest", "pile"): [1, 1, 1, 1]})
    try:
        bench_seeds.main(["--dataset", str(dataset), "--work", str(work), "--rounds", "3", "--real-depth", str(tmp_path)])
    except SystemExit as err:
        assert "4 rounds, not 0, 3" in str(err) and "move it away" in str(err)
    else:
        raise AssertionError("a results.json of 4 rounds was taken for 3")
