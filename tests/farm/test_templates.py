"""Job templates for render farms: Open Job Description run by openjd, Flamenco's compile function under node.

Both make `python -m bingrasp.farm chunk` commands over ranges of scenes; what they
render is compared with the plain command's dataset.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from bingrasp.farm.cli import build_parser
from bingrasp.farm.ranges import split_range

from .compare import differences
from .conftest import REPO, plain_scenes

TEMPLATES = REPO / "farm" / "templates"
HARNESS = Path(__file__).with_name("flamenco_harness.js")
OPENJD = Path(sys.executable).with_name("openjd")


@pytest.fixture(scope="module")
def plain_four(tmp_path_factory, scene_library) -> Path:
    return plain_scenes(scene_library, tmp_path_factory.mktemp("plain") / "ds", 4)


def test_openjd_template_renders_the_plain_dataset_in_chunks(tmp_path, scene_library, plain_four):
    if not OPENJD.exists():
        pytest.skip("openjd is not installed (pip install -e '.[farm]')")
    out = tmp_path / "ds"
    params = {
        "Library": scene_library,
        "Out": out,
        "SceneRange": "0-3",
        "ChunkSize": 2,
        "RecycleAfter": 1,
        "Seed": 4,
        "RenderPreset": "labels",
        "Python": sys.executable,
    }
    argv = [str(OPENJD), "run", str(TEMPLATES / "openjd" / "bingrasp_scenes.yaml"), "--step", "Finish", "--run-dependencies"]
    for key, value in params.items():
        argv += ["-p", f"{key}={value}"]
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=240, check=False, cwd=tmp_path)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-3000:]
    # two chunks of the Render step (the scene range as the task parameter), then the closing step
    assert "Scenes(CHUNK[INT]) = 0-1" in log and "Scenes(CHUNK[INT]) = 2-3" in log, log[-3000:]
    assert '"range": "0-1"' in log and '"range": "2-3"' in log and '"range": "0-3"' in log
    assert differences(plain_four, out) == []


def _compile_flamenco(settings: dict) -> subprocess.CompletedProcess:
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed: the Flamenco job type's compile function cannot run")
    return subprocess.run(
        [node, str(HARNESS), str(TEMPLATES / "flamenco" / "bingrasp_scenes.js"), json.dumps(settings)],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


def test_flamenco_job_type_makes_one_chunk_command_per_range_and_they_render_the_plain_dataset(tmp_path, scene_library, plain_four):
    out = tmp_path / "ds"
    settings = {
        "python": sys.executable,
        "library": str(scene_library),
        "out": str(out),
        "scenes": "0-3",
        "chunk_size": 3,
        "recycle_after": 2,
        "seed": 4,
        "render_preset": "labels",
    }
    proc = _compile_flamenco(settings)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    made = json.loads(proc.stdout)
    assert {"python", "library", "out", "scenes", "chunk_size", "seed"} <= set(made["settings"])
    tasks = made["tasks"]
    renders, finish = tasks[:-1], tasks[-1]
    assert [t["name"] for t in renders] == ["scenes 0-2", "scenes 3"]
    assert finish["dependencies"] == ["scenes 0-2", "scenes 3"]
    parser = build_parser()
    ranges = []
    for task in tasks:
        (command,) = task["commands"]
        assert command["type"] == "exec" and command["parameters"]["exe"] == sys.executable
        args = command["parameters"]["args"]
        assert args[:3] == ["-m", "bingrasp.farm", "chunk"]
        split = args.index("--")
        ns = parser.parse_args(args[2:split])  # the farm's own parser accepts what the job type wrote
        assert ns.out == str(out)
        assert args[split + 1 :] == ["--library", str(scene_library), "--seed", "4", "--preset", "labels"]
        ranges.append(ns.range)
    assert ranges == ["0-2", "3", "0-3"]
    assert [f"{a}-{b - 1}" if b - a > 1 else str(a) for a, b in split_range(0, 4, 3)] == ranges[:2]
    # run the commands as a Flamenco worker would, in order: the same dataset as one machine's
    for task in tasks:
        params = task["commands"][0]["parameters"]
        run = subprocess.run([params["exe"], *params["args"]], capture_output=True, text=True, timeout=180, check=False, cwd=REPO)
        assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    assert differences(plain_four, out) == []


def test_flamenco_job_type_refuses_a_bad_scene_range():
    proc = _compile_flamenco(
        {
            "python": "python",
            "library": "L",
            "out": "D",
            "scenes": "7-2",
            "chunk_size": 2,
            "recycle_after": 1,
            "seed": 0,
            "render_preset": "labels",
        }
    )
    assert proc.returncode == 3
    assert "scenes" in json.loads(proc.stdout)["error"] and "FIRST <= LAST" in proc.stdout


def test_slurm_example_in_the_docs_uses_the_chunk_command():
    text = (REPO / "docs" / "scaling_out.md").read_text(encoding="utf-8")
    block = text.split("#SBATCH --array", 1)[1].split("```", 1)[0]
    assert "python -m bingrasp.farm chunk --range" in block and "SLURM_ARRAY_TASK_ID" in block
    assert "--dependency=afterok" in text  # the closing pass waits for the array
