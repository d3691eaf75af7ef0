"""The grasp simulation through Ray: the plain command's library, a worker killed mid-run, reruns, loopback only."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from . import procs
from .compare import differences
from .conftest import REPO, SIM_SETTINGS, run_farm

pytestmark = pytest.mark.usefixtures("ray_available")
OBJECTS = ["builtin:cube", "builtin:sphere"]


def _plain_library(out):
    proc = subprocess.run(
        [sys.executable, "-m", "bingrasp.sim", "run", *OBJECTS, "--out", str(out), "--workers", "1", *SIM_SETTINGS, "--progress-json"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return out


def _kill_a_trials_worker_and_check_sockets(living: dict, state: dict) -> None:
    """Once a Ray worker runs trials: check where Ray listens, then SIGKILL that worker (once)."""
    if "killed" in state:
        return
    workers = [pid for pid, cmd in living.items() if cmd.startswith("ray::trials_remote")]
    if not workers:
        return
    state.setdefault("first_seen", time.monotonic())
    if time.monotonic() - state["first_seen"] < 0.3:
        return
    pid = workers[0]
    mine = procs.net_namespace("self")
    spaces = {procs.net_namespace(p) for p in living} - {None}
    state["namespaces"] = spaces
    state["interfaces"] = procs.interfaces(pid)
    state["listening_inside"] = len(procs.listening_inodes(pid))
    ray_pids = {p for p, cmd in living.items() if "ray" in cmd or "gcs_server" in cmd or "raylet" in cmd}
    state["host_listeners"] = procs.host_listeners_of(ray_pids)
    held = set().union(*(procs.socket_inodes(p) for p in ray_pids))
    state["held_host_listeners"] = held & procs.listening_inodes("self")
    state["own_namespace_used"] = mine in {procs.net_namespace(p) for p in ray_pids}
    os.kill(pid, signal.SIGKILL)
    state["killed"] = (pid, living[pid])


def test_sim_through_ray_is_the_plain_library_after_a_sigkill_and_a_rerun_finishes_what_is_missing(tmp_path):
    plain = _plain_library(tmp_path / "plain")
    lib = tmp_path / "ray"
    summary = tmp_path / "summary.json"
    args = [
        "run",
        "sim",
        *OBJECTS,
        "--out",
        str(lib),
        *SIM_SETTINGS,
        "--num-cpus",
        "2",
        "--candidates-per-task",
        "6",
        "--summary-json",
        str(summary),
    ]
    run = run_farm(args, watch=_kill_a_trials_worker_and_check_sockets)
    assert run.returncode == 0, run.output[-3000:]
    state = run.state
    # a Ray worker in the middle of a trials task was killed, and the run still finished every object
    assert "killed" in state, f"no trials worker was seen to kill:\n{run.output[-2000:]}"
    assert state["killed"][1].startswith("ray::trials_remote")
    assert differences(plain, lib) == []
    # Ray listened (inside), but only in a namespace whose one interface is loopback; nothing on the host's interfaces
    assert state["listening_inside"] > 0
    assert state["interfaces"] == ["lo"]
    assert not state["own_namespace_used"]
    assert state["host_listeners"] == [] and state["held_host_listeners"] == set()
    first = json.loads(summary.read_text())
    assert sorted(first["written"]) == ["cube", "sphere"] and first["failed"] == []
    # a rerun finishes only what is missing: the deleted object is simulated again, the complete one is not touched
    cube = lib / "objects" / "cube.json"
    stamp = cube.stat().st_mtime_ns
    (lib / "objects" / "sphere.json").unlink()
    again = run_farm(args)
    assert again.returncode == 0, again.output[-3000:]
    second = json.loads(summary.read_text())
    assert second["skipped"] == ["cube"] and second["written"] == ["sphere"] and second["failed"] == []
    assert second["tasks"] < first["tasks"]  # no trials task for the cube
    assert cube.stat().st_mtime_ns == stamp
    assert differences(plain, lib) == []
