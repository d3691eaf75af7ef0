"""Registering the add-on from the package: symmetric, repeatable, and free of heavy imports."""

import json
import subprocess
import sys
from pathlib import Path

import bpy
import pytest

import bingrasp
from bingrasp.addon.registration import CLASSES

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.compat
def test_register_unregister_twice_leaves_nothing():
    for _ in range(2):
        bingrasp.register()
        assert all(cls.is_registered for cls in CLASSES)
        bingrasp.unregister()
        assert not [cls.__name__ for cls in CLASSES if cls.is_registered]
        assert not [cls.__name__ for cls in CLASSES if hasattr(bpy.types, cls.__name__)]


@pytest.mark.compat
def test_class_names_follow_blender_conventions():
    for cls in CLASSES:
        assert cls.__name__.startswith(("BINGRASP_OT_", "BINGRASP_PT_", "BINGRASP_AP_", "BINGRASP_UL_", "BINGRASP_MT_", "BINGRASP_PG_")), (
            cls.__name__
        )


@pytest.mark.compat
def test_check_interpreter_reports_instead_of_raising(registered_addon, tmp_path):
    missing = tmp_path / "no-such-python"
    assert bpy.ops.bingrasp.check_interpreter(python_path=str(missing)) == {"FINISHED"}
    assert bpy.ops.bingrasp.check_interpreter(python_path=sys.executable) == {"FINISHED"}


BLOCKED = ("pybullet", "trimesh", "scipy", "sklearn", "torch", "cv2")

NO_HEAVY_SCRIPT = r"""
import importlib.abc, json, sys
BLOCKED = %r
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ImportError(f"{name} is blocked in this test")
        return None
sys.meta_path.insert(0, Block())
import bpy, numpy
import bingrasp
bingrasp.register()
from bingrasp.addon.registration import CLASSES
ok = all(c.is_registered for c in CLASSES)
bingrasp.unregister()
print("RESULT " + json.dumps({"ok": ok, "loaded": sorted(m for m in sys.modules if m.split(".")[0] in BLOCKED)}))
"""


def test_addon_registers_without_pybullet_trimesh_scipy_torch():
    proc = subprocess.run(
        [sys.executable, "-c", NO_HEAVY_SCRIPT % (BLOCKED,)], capture_output=True, text=True, timeout=300, cwd=REPO.parent
    )
    lines = [line for line in proc.stdout.splitlines() if line.startswith("RESULT ")]
    assert proc.returncode == 0 and lines, proc.stdout + proc.stderr
    result = json.loads(lines[-1][7:])
    assert result == {"ok": True, "loaded": []}
