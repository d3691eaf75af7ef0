"""Fixtures of the farm tests: farm runs as bounded subprocesses in a loopback-only network, and plain references.

Every Ray the tests start is a local cluster of the farm command (``--address local
--num-cpus 2 --isolate-network``): it runs in a network namespace whose only
interface is ``lo``, is stopped by the command itself (``ray.shutdown``), and the
test waits for all of its processes to be gone (and ends any that are not).
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from . import procs

REPO = Path(__file__).resolve().parents[2]
GENERATE = REPO / "headless" / "generate.py"
SIM_SETTINGS = [
    "--preset",
    "quick",
    "--seed",
    "3",
    "--set",
    "candidates.max_candidates=8",
    "--set",
    "trials.max_trials=10",
    "--set",
    "candidates.n_roll=1",
]
SCENE_SETTINGS = ["--seed", "4", "--preset", "labels"]


@dataclass
class FarmRun:
    returncode: int
    output: str
    seconds: float
    seen: dict = field(default_factory=dict)  # pid -> command line, of every process the run had
    watch_errors: list = field(default_factory=list)


def run_farm(farm_args: list[str], generate_args: list[str] | None = None, watch=None, timeout_s: float = 150) -> FarmRun:
    """``python -m bingrasp.farm FARM_ARGS --isolate-network [-- GENERATE_ARGS]``, bounded in time.

    ``watch(pids, state)`` is called every 50 ms with the run's living descendants
    (dict pid -> command line) and a dict it may keep state in.
    """
    argv = [sys.executable, "-m", "bingrasp.farm", *farm_args, "--isolate-network", "--no-progress"]
    if generate_args:
        argv += ["--", *generate_args]
    started = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    run = FarmRun(0, "", 0.0)
    chunks: list[str] = []
    reader = threading.Thread(target=lambda: chunks.append(proc.stdout.read()), daemon=True)
    reader.start()
    state: dict = {}
    try:
        while proc.poll() is None:
            if time.perf_counter() - started > timeout_s:
                raise AssertionError(f"farm run took longer than {timeout_s} s: {argv}")
            living = {pid: procs.cmdline(pid) for pid in procs.descendants(proc.pid)}
            run.seen.update(living)
            if watch is not None:
                try:
                    watch(living, state)
                except AssertionError as err:
                    run.watch_errors.append(str(err))
            time.sleep(0.05)
    finally:
        leftovers = procs.descendants(proc.pid) if proc.poll() is None else []
        procs.kill_all([proc.pid] if proc.poll() is None else [])
        procs.kill_all(leftovers)
        proc.wait(timeout=30)
        reader.join(timeout=30)
    run.returncode, run.output, run.seconds = proc.returncode, "".join(chunks), time.perf_counter() - started
    run.state = state
    still = procs.wait_gone(run.seen, timeout_s=20)
    procs.kill_all(still)
    assert not still, f"processes of the farm run outlived it: {[run.seen[p] for p in still]}"
    return run


@pytest.fixture(scope="session")
def ray_available():
    """Ray, and a loopback-only network namespace to start it in (else the Ray tests skip, saying why)."""
    ray = pytest.importorskip("ray", reason="Ray is not installed (pip install -e '.[farm]')")
    from bingrasp.farm.errors import FarmError
    from bingrasp.farm.netns import wrap

    try:
        argv = wrap([sys.executable, "-c", "pass"])
    except FarmError as err:
        pytest.skip(str(err))
    probe = subprocess.run(argv, capture_output=True, text=True, timeout=60, check=False)
    if probe.returncode != 0:
        pytest.skip(
            f"no loopback-only network namespace here (unprivileged user namespaces off?): {probe.stderr.strip()[-300:]}; "
            "the tests start Ray only where nothing it opens can be reached from outside"
        )
    return ray


@pytest.fixture(scope="session")
def scene_library(tmp_path_factory) -> Path:
    """The built-in library of primitive shapes (analytic grasps), made once by generate.py."""
    base = tmp_path_factory.mktemp("builtin")
    subprocess.run(
        [sys.executable, str(GENERATE), "--out", str(base), "--scenes", "1", "--preset", "labels", "--no-progress"],
        check=True,
        capture_output=True,
        timeout=120,
    )
    return base / "library"


def plain_scenes(library: Path, out: Path, scenes: int) -> Path:
    """The plain command's dataset of scenes 0..scenes-1."""
    proc = subprocess.run(
        [
            sys.executable,
            str(GENERATE),
            "--out",
            str(out),
            "--scenes",
            str(scenes),
            "--library",
            str(library),
            *SCENE_SETTINGS,
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    return out
