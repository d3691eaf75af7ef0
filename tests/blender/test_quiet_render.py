"""Blender's "Saved: ..." line of every still does not interleave with the scene progress (issue 18, case 6)."""

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_rendered_scenes_print_only_bingrasps_lines(tmp_path):
    out = tmp_path / "ds"
    cmd = [
        sys.executable,
        str(REPO / "headless" / "generate.py"),
        "--out",
        str(out),
        "--scenes",
        "2",
        "--no-progress",
        "--set",
        "render.engine='workbench'",
        "--set",
        "camera.resolution_scale=0.25",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (out / "scenes" / "scene_000001" / "rgb.png").is_file()  # the stills were written
    for stream in (proc.stdout, proc.stderr):
        assert "Saved:" not in stream and "Time:" not in stream
    lines = proc.stdout.splitlines()
    assert [line.split()[0] for line in lines if line.startswith("[")] == ["[1/2]", "[2/2]"]
    assert all(line.startswith(("[", "no --library", "2 scene(s) written")) for line in lines), proc.stdout
