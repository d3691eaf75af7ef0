"""Scene ranges through Ray: the plain command's dataset after a SIGKILL, reruns, and GPUs per task."""

from __future__ import annotations

import json
import os
import signal
import sys
import textwrap
import time

import pytest

from .compare import differences
from .conftest import SCENE_SETTINGS, plain_scenes, run_farm

pytestmark = pytest.mark.usefixtures("ray_available")


def _kill_one_generate_process(out_marker: str):
    def watch(living: dict, state: dict) -> None:
        if "killed" in state:
            return
        for pid, cmd in living.items():
            if "generate.py" in cmd and out_marker in cmd and "--start 2 " in cmd + " ":
                state.setdefault(pid, time.monotonic())
                if time.monotonic() - state[pid] > 0.4:  # bpy is loaded and the scene under way
                    os.kill(pid, signal.SIGKILL)
                    state["killed"] = cmd
                return

    return watch


def test_scene_ranges_through_ray_are_the_plain_dataset_after_a_sigkill(tmp_path, scene_library):
    plain = plain_scenes(scene_library, tmp_path / "plain", 6)
    out = tmp_path / "ray"
    summary = tmp_path / "summary.json"
    args = [
        "run",
        "scenes",
        "--out",
        str(out),
        "--scenes",
        "6",
        "--scenes-per-task",
        "2",
        "--recycle-after",
        "1",
        "--num-cpus",
        "2",
        "--summary-json",
        str(summary),
    ]
    gen = ["--library", str(scene_library), *SCENE_SETTINGS]
    run = run_farm(args, gen, watch=_kill_one_generate_process(str(out)))
    assert run.returncode == 0, run.output[-3000:]
    assert "killed" in run.state, f"the generate.py process of scene 2 was not seen:\n{run.output[-2000:]}"
    assert differences(plain, out) == []
    first = json.loads(summary.read_text())
    # three ranges of two scenes, each in two fresh processes (recycled after one scene), none on a GPU
    assert [t["range"] for t in first["tasks"]] == ["0-1", "2-3", "4-5"]
    assert all(t["processes"] == 2 and t["gpu_ids"] == [] for t in first["tasks"])
    assert len({t["pid"] for t in first["tasks"]}) >= 1
    # rerun: every range is complete, only the closing plain pass runs, and the data stays the same
    again = run_farm(args, gen)
    assert again.returncode == 0, again.output[-3000:]
    second = json.loads(summary.read_text())
    assert second["tasks"] == [] and second["skipped_ranges"] == 3
    assert differences(plain, out) == []


FAKE_BLENDER = """\
#!{python}
# stands in for blender -b -P generate.py --: records the devices it was given, and how
import json, os, sys, time
argv = sys.argv[1:]
out = argv[argv.index("--out") + 1]
records = os.path.join(os.path.dirname(out), "records")
os.makedirs(records, exist_ok=True)
gpu = "render.device=GPU" in argv and argv[argv.index("--scenes") + 1] == "1"  # a range, not the closing pass
name = os.path.join(records, f"{{time.monotonic_ns()}}-{{os.getpid()}}.json")
with open(name, "w") as handle:
    json.dump({{"argv": argv, "cuda": os.environ.get("CUDA_VISIBLE_DEVICES"), "gpu": gpu}}, handle)
deadline = time.monotonic() + 30
while gpu and len(os.listdir(records)) < 2 and time.monotonic() < deadline:  # the first two run side by side
    time.sleep(0.05)
"""


def test_each_gpu_task_renders_on_the_device_ray_assigned_it(tmp_path):
    fake = tmp_path / "fake-blender"
    fake.write_text(FAKE_BLENDER.format(python=sys.executable))
    fake.chmod(0o755)
    out, summary = tmp_path / "ds", tmp_path / "summary.json"
    args = [
        "run",
        "scenes",
        "--out",
        str(out),
        "--scenes",
        "4",
        "--scenes-per-task",
        "1",
        "--num-cpus",
        "2",
        "--num-gpus",
        "2",
        "--gpus-per-task",
        "1",
        "--blender",
        str(fake),
        "--summary-json",
        str(summary),
    ]
    run = run_farm(args, ["--library", str(tmp_path / "lib"), "--seed", "0"])
    assert run.returncode == 0, run.output[-3000:]
    records = [json.loads(p.read_text()) for p in sorted((tmp_path / "records").iterdir())]
    assert len(records) == 5  # four ranges on GPUs, then the closing pass over all four scenes
    closing = [r for r in records if r["argv"][r["argv"].index("--scenes") + 1] == "4"]
    assert len(closing) == 1 and "render.device=GPU" in closing[0]["argv"]  # the same config as the ranges: one dataset
    rendered = [r for r in records if r["gpu"]]
    assert len(rendered) == 4
    for r in rendered:
        assert r["argv"][:4] == ["-b", "--python-exit-code", "1", "-P"] and r["argv"][4].endswith("generate.py")
        assert r["cuda"] in ("0", "1"), r
    # the two ranges that ran side by side had a device each
    assert {rendered[0]["cuda"], rendered[1]["cuda"]} == {"0", "1"}
    tasks = json.loads(summary.read_text())["tasks"]
    assert sorted(t["range"] for t in tasks) == ["0", "1", "2", "3"]
    for t in tasks:
        assert len(t["gpu_ids"]) == 1 and t["env_devices"] == str(t["gpu_ids"][0])


def test_fake_blender_source_is_valid_python():
    compile(FAKE_BLENDER.format(python=sys.executable), "fake-blender", "exec")
    assert textwrap.dedent(FAKE_BLENDER).startswith("#!")
