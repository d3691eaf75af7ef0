"""benchmarks/bench_distractors.py: the networks compared are told apart by their folders."""

import importlib.util
from pathlib import Path

import pytest

path = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_distractors.py"
spec = importlib.util.spec_from_file_location("bench_distractors", path)
bench_distractors = importlib.util.module_from_spec(spec)
spec.loader.exec_module(bench_distractors)


def test_models_in_folders_of_one_name_keep_apart(tmp_path):
    a, b, c = tmp_path / "runs" / "a" / "model", tmp_path / "runs" / "b" / "model", tmp_path / "other"
    assert bench_distractors.distinct_names([a, b, c]) == ["a/model", "b/model", f"{tmp_path.name}/other"]
    assert bench_distractors.distinct_names([a, c]) == ["model", "other"]


def test_a_model_given_twice_is_refused(tmp_path):
    with pytest.raises(SystemExit, match="given twice"):
        bench_distractors.distinct_names([tmp_path / "m", tmp_path / "x" / ".." / "m"])
