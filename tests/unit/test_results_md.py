"""benchmarks/results_md.py replaces one section of RESULTS.md and keeps the others."""

import importlib.util
from pathlib import Path

spec = importlib.util.spec_from_file_location("results_md", Path(__file__).resolve().parents[2] / "benchmarks" / "results_md.py")
results_md = importlib.util.module_from_spec(spec)
spec.loader.exec_module(results_md)


def test_a_section_is_replaced_and_the_others_kept(tmp_path):
    path = tmp_path / "RESULTS.md"
    results_md.record("A", ["a 1"], ["bench_a.py"], path)
    results_md.record("B", ["b 1"], ["bench_b.py"], path)
    results_md.record("A", ["a 2"], ["bench_a.py", "--fast"], path)
    text = path.read_text()
    assert text.count("## A") == 1 and text.count("## B") == 1
    assert "a 2" in text and "a 1" not in text and "b 1" in text and "`bench_a.py --fast`" in text
    assert text.index("## A") < text.index("## B")  # the section stays where it was
    assert "cores" in text and results_md.cpu_model() in text
