"""Every command line of the project answers --help (argparse formats help strings lazily)."""

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

COMMANDS = [
    ["-m", "bingrasp", "--help"],
    ["-m", "bingrasp.sim", "run", "--help"],
    ["-m", "bingrasp.sim", "report", "--help"],
    ["-m", "bingrasp.dataset", "export", "--help"],
    ["-m", "bingrasp.dataset", "report", "--help"],
    ["-m", "bingrasp.dataset", "rescore", "--help"],
    ["-m", "bingrasp.model", "train", "--help"],
    ["-m", "bingrasp.model", "evaluate", "--help"],
    ["-m", "bingrasp.model", "predict", "--help"],
    ["-m", "bingrasp.picking", "bench", "--help"],
    [str(REPO / "headless" / "generate.py"), "--help"],
    *[[str(p), "--help"] for p in sorted((REPO / "benchmarks").glob("bench_*.py"))],
]


@pytest.mark.parametrize("argv", COMMANDS, ids=[" ".join(Path(a).name for a in c[:-1]) for c in COMMANDS])
def test_help(argv):
    proc = subprocess.run([sys.executable, *argv], capture_output=True, text=True, timeout=120, cwd=REPO.parent)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "usage:" in proc.stdout
