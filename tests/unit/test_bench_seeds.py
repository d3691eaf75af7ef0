"""benchmarks/bench_seeds.py: finished steps in its work folder are reused, and each network is compared round by round."""

import importlib.util
import json
from pathlib import Path

import pytest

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


def _training(model: Path, finished: bool) -> None:
    """A model folder as training leaves it: model.json (written at every better epoch) and the last checkpoint."""
    from bingrasp.model.checkpoint import LAST, save_state

    model.mkdir(parents=True)
    (model / "model.json").write_text("{}")
    save_state(model / LAST, {"epoch": 2, "finished": finished})


def test_a_training_cut_short_is_finished_before_its_network_is_benchmarked(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(bench_seeds, "run_step", lambda argv, log: calls.append(argv))
    args = type("Args", (), {"dataset": tmp_path / "ds", "preset": "quick", "train_config": None})
    _training(tmp_path / "done" / "model", finished=True)
    assert bench_seeds.train(tmp_path / "done", 0, "fp32", args) is None and not calls  # reused
    _training(tmp_path / "cut" / "model", finished=False)  # model.json of an earlier epoch, the run not at its end
    assert bench_seeds.train(tmp_path / "cut", 1, "fp32", args) is not None
    assert calls and calls[0][3:6] == ["train", tmp_path / "ds", "--out"] and calls[0][-4:] == ["--seed", 1, "--precision", "fp32"]
    assert "--config" not in calls[0]
    args.train_config = tmp_path / "ema.toml"  # a [train] table over the preset goes to every training
    assert bench_seeds.train(tmp_path / "other", 2, "bf16", args) is not None
    assert calls[1][-6:] == ["--config", tmp_path / "ema.toml", "--seed", 2, "--precision", "bf16"]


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
    _training(run / "model", finished=True)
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


def test_a_missing_train_config_is_refused_before_any_run(tmp_path, capsys):
    dataset = tmp_path / "ds"
    dataset.mkdir()
    (dataset / "dataset.json").write_text("{}")
    with pytest.raises(SystemExit):
        bench_seeds.main(["--dataset", str(dataset), "--work", str(tmp_path / "w"), "--train-config", str(tmp_path / "no.toml")])
    err = capsys.readouterr().err
    assert f"--train-config {tmp_path / 'no.toml'}: no such file" in err
    assert not (tmp_path / "w").exists()
