"""Ranges, commands and option errors of farm/, without Ray."""

from __future__ import annotations

import subprocess
import sys

import pytest

from bingrasp.farm import cluster
from bingrasp.farm.cli import main
from bingrasp.farm.errors import FarmError, TaskKilled
from bingrasp.farm.ranges import format_range, parse_range, split_range
from bingrasp.farm.scene_tasks import SceneJob, missing_ranges
from bingrasp.farm.subproc import run_command

from .conftest import REPO


def test_ranges_split_parse_and_format():
    assert split_range(3, 12, 4) == [(3, 7), (7, 11), (11, 12)]
    assert [format_range(a, b) for a, b in split_range(0, 5, 2)] == ["0-1", "2-3", "4"]
    assert parse_range("4-7") == (4, 8) and parse_range(" 8 ") == (8, 9)
    for bad in ("7-4", "a-b", "1-2-3", "-1"):
        with pytest.raises(FarmError, match="--range"):
            parse_range(bad)
    with pytest.raises(FarmError, match="at least 1"):
        split_range(0, 4, 0)


def test_missing_ranges_skip_complete_scenes(tmp_path):
    for index in (0, 1, 3):
        folder = tmp_path / "scenes" / f"scene_{index:06d}"
        folder.mkdir(parents=True)
        (folder / "annotation.json").write_text("{}")
    (tmp_path / "scenes" / "scene_000002").mkdir()  # no annotation: not a scene
    assert missing_ranges(tmp_path, 0, 6, 2) == [(2, 4), (4, 6)]


def test_scene_commands_for_bpy_and_for_a_blender_binary():
    job = SceneJob("/d", ("--library", "/l", "--no-progress"), python="/py")
    assert job.command(4, 8) == [
        "/py",
        str(REPO / "headless" / "generate.py"),
        "--out",
        "/d",
        "--start",
        "4",
        "--scenes",
        "4",
        "--library",
        "/l",
        "--no-progress",
    ]
    blender = SceneJob("/d", (), blender="/opt/blender/blender").command(0, 1)
    assert blender[:6] == ["/opt/blender/blender", "-b", "--python-exit-code", "1", "-P", str(REPO / "headless" / "generate.py")]
    assert blender[6] == "--"


def test_a_command_killed_by_a_signal_raises_task_killed():
    with pytest.raises(TaskKilled, match="SIGKILL"):
        run_command([sys.executable, "-c", "import os, signal; os.kill(os.getpid(), signal.SIGKILL)"])
    assert run_command([sys.executable, "-c", "print('hi'); raise SystemExit(3)"]).returncode == 3


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["run", "sim", "--out", "/tmp/x", "--address", "nowhere"], "--address 'nowhere'"),
        (["run", "sim", "--out", "/tmp/x", "--address", "auto", "--num-cpus", "2"], "--num-cpus: only with --address local"),
        (["run", "sim", "--out", "/tmp/x", "--candidates-per-task", "0"], "--candidates-per-task 0"),
        (["run", "sim", "--out", "/tmp/x", "--set", "trials"], "--set 'trials'"),
        (["run", "scenes", "--out", "/tmp/x", "--scenes", "4", "--", "--shard", "0/2", "--library", "L"], "--shard after --"),
        (["run", "scenes", "--out", "/tmp/x", "--scenes", "4"], "--library LIB"),
        (["run", "scenes", "--out", "/tmp/x", "--scenes", "0", "--", "--library", "L"], "--scenes 0"),
        (["chunk", "--range", "3-1", "--out", "/tmp/x"], "--range '3-1'"),
    ],
)
def test_bad_options_name_the_option_and_the_fix(argv, needle, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and needle in err, err


def test_without_ray_the_error_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray fails as if it were not installed
    with pytest.raises(FarmError, match=r"bingrasp\[farm\]"):
        cluster.import_ray()


def test_netns_refuses_to_run_where_more_than_loopback_is_visible():
    # this test process sees the host's interfaces: the wrapper's inner half must refuse rather than run unisolated
    from bingrasp.farm import netns

    if netns.interfaces() == ["lo"]:
        pytest.skip("this machine has only loopback")
    proc = subprocess.run(
        [sys.executable, "-m", "bingrasp.farm.netns", "--", sys.executable, "-c", "print('ran')"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode != 0 and "ran" not in proc.stdout
