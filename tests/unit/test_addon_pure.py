"""The add-on's bpy-free helpers: grasp filters, glyph geometry, the simulation subprocess."""

import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from bingrasp.common.sim_process import SimulationProcess, SimulationRequest, SimulationStatus, apply_event
from bingrasp.scene.glyphs import glyph_batch, glyph_segments, quality_colour
from bingrasp.scene.grasp_filter import grasp_visible, sort_order


def test_grasp_filter():
    assert grasp_visible(0.5, True, "", 0.4, "ALL")
    assert not grasp_visible(0.3, True, "", 0.4, "ALL")
    assert grasp_visible(0.5, True, "", 0.0, "REACHABLE") and not grasp_visible(0.5, False, "blocked_by_wall", 0.0, "REACHABLE")
    assert grasp_visible(0.5, False, "blocked_by_wall", 0.0, "REJECTED")
    assert grasp_visible(0.5, False, "blocked_by_wall", 0.0, "blocked_by_wall")
    assert not grasp_visible(0.5, False, "target_covered", 0.0, "blocked_by_wall")


def test_sort_order_by_quality():
    assert sort_order([0.2, 0.9, 0.5]) == [2, 0, 1]
    assert sort_order([0.2, 0.9, 0.5], descending=False) == [0, 2, 1]


def test_glyph_geometry_and_colours():
    segs = glyph_segments(0.06)
    assert segs.shape == (4, 2, 3)
    np.testing.assert_allclose(segs[0, 0], [0, -0.03, 0])  # first finger pad on -y
    np.testing.assert_allclose(segs[3, 1, 2], -0.05)  # stem ends 2 + 3 cm behind the pads (towards the hand)
    assert quality_colour(0.0)[:2] == (1.0, 0.0) and quality_colour(1.0)[:2] == (0.0, 1.0)
    T = np.eye(4)
    T[:3, 3] = [1, 2, 3]
    pos, col = glyph_batch(np.stack([np.eye(4), T]), np.array([0.04, 0.04]), [(1, 0, 0, 1), (0, 1, 0, 1)], highlight=1)
    assert pos.shape == (16, 3) and col.shape == (16, 4)
    np.testing.assert_allclose(pos[8], [1, 2 - 0.03, 3])  # highlighted: 1.5x
    assert tuple(col[8]) == (1, 1, 1, 1)


def test_progress_events():
    status = SimulationStatus()
    apply_event(status, {"event": "object_start", "object": "ring", "done": 1, "total": 4})
    assert status.fraction == 0.25 and "ring" in status.message
    apply_event(status, {"event": "object_failed", "object": "broken.obj", "error": "zero volume"})
    assert status.errors == ["broken.obj: zero volume"]


def test_request_is_an_argument_list(tmp_path):
    req = SimulationRequest(
        python=sys.executable,
        library_dir=str(tmp_path / "lib; rm -rf ~"),
        meshes=[tmp_path / "a b.obj"],
        unit="mm",
        preset="quick",
        workers=2,
    )
    argv = req.argv()
    assert argv[:4] == [sys.executable, "-m", "bingrasp.sim", "run"]
    assert str(tmp_path / "a b.obj") in argv and str(tmp_path / "lib; rm -rf ~") in argv
    assert argv[argv.index("--unit") + 1] == "mm" and "--progress-json" in argv


def test_process_progress_and_failure(tmp_path):
    fake = tmp_path / "fake_sim.py"
    fake.write_text(
        textwrap.dedent("""
        import json, sys
        print(json.dumps({"event": "object_done", "object": "cube", "done": 1, "total": 2}), flush=True)
        print("a log line", flush=True)
        print(json.dumps({"event": "object_failed", "object": "bad.obj", "error": "not watertight and unrepairable"}), flush=True)
        sys.exit(3)
    """)
    )
    req = SimulationRequest(python=sys.executable, library_dir=str(tmp_path), extra_args=[])
    req.argv = lambda: [sys.executable, str(fake)]
    proc = SimulationProcess(req)
    import time

    deadline = time.monotonic() + 30
    while not proc.poll().finished and time.monotonic() < deadline:
        time.sleep(0.05)
    status = proc.status
    assert status.finished and status.returncode == 3
    assert status.fraction == 0.5
    assert status.errors == ["bad.obj: not watertight and unrepairable"]
    assert status.log_tail == ["a log line"]


def test_process_cancel(tmp_path):
    req = SimulationRequest(python=sys.executable, library_dir=str(tmp_path))
    req.argv = lambda: [sys.executable, "-c", "import time; time.sleep(60)"]
    proc = SimulationProcess(req)
    proc.cancel(grace_s=5)
    assert proc.status.finished and proc.status.returncode != 0


def test_missing_interpreter(tmp_path):
    with pytest.raises(FileNotFoundError, match="preferences"):
        SimulationProcess(SimulationRequest(python=str(tmp_path / "nope"), library_dir=str(tmp_path)))


REPO = Path(__file__).resolve().parents[2]
PURE_MODULES = sorted(
    f"bingrasp.{side}.{path.stem}" for side in ("scene", "common") for path in (REPO / side).glob("*.py") if path.stem != "__init__"
)

NO_BPY_SCRIPT = r"""
import importlib, importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("bpy", "mathutils", "bmesh", "gpu"):
            raise ImportError(name + " is blocked")
sys.meta_path.insert(0, Block())
for name in sys.argv[1:]:
    importlib.import_module(name)
print("ok")
"""


def test_scene_core_and_common_import_without_bpy():
    import subprocess

    assert "bingrasp.scene.config" in PURE_MODULES and "bingrasp.common.png" in PURE_MODULES
    proc = subprocess.run([sys.executable, "-c", NO_BPY_SCRIPT, *PURE_MODULES], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr[-2000:]


def _blender_modules_in_addon() -> tuple[set, set]:
    """(addon modules that reach bpy directly or through a sibling, all addon modules)."""
    import ast

    blender_roots = {"bpy", "mathutils", "bmesh", "gpu", "gpu_extras", "bpy_extras", "blf"}
    imports = {}
    for path in (REPO / "addon").glob("*.py"):
        if path.stem == "__init__":
            continue
        names = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                if node.level == 0:
                    names.add((node.module or "").split(".")[0])
                elif node.level == 1:
                    names |= {f"addon.{node.module}"} if node.module else {f"addon.{a.name}" for a in node.names}
        imports[path.stem] = names
    blender = {m for m, names in imports.items() if names & blender_roots}
    grew = True
    while grew:
        grew = False
        for m, names in imports.items():
            if m not in blender and any(n.startswith("addon.") and n[6:] in blender for n in names):
                blender.add(m)
                grew = True
    return blender, set(imports)


def test_every_addon_module_is_blender_code():
    """The plain scene core lives in scene/: a bpy-free module in addon/ is in the wrong place."""
    blender, every = _blender_modules_in_addon()
    assert "bl_build" in blender and "session" in blender  # session reaches bpy through overlay
    assert every - blender == set(), f"bpy-free modules in addon/ (move them to scene/ or common/): {sorted(every - blender)}"
