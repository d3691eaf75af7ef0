"""The repository is a valid Blender extension: validate, build, install, enable, disable.

Runs Blender's own extension tool (shipped inside the bpy wheel) and a fresh bpy
process with a throw-away user resource folder, so nothing of the developer's own
Blender set-up is touched.
"""

import importlib.util
import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.compat

EXCLUDED_TOP = {"tests", "benchmarks", "scripts", "sim", "model", "dataset", ".venv", ".ci", "outputs", ".git"}


def blender_ext_tool() -> Path:
    bpy_dir = Path(importlib.util.find_spec("bpy").origin).parent
    found = sorted(bpy_dir.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    assert found, f"Blender's extension tool is not inside the bpy wheel at {bpy_dir}"
    return found[0]


def run_tool(*args, cwd=REPO):
    proc = subprocess.run([sys.executable, str(blender_ext_tool()), *args], cwd=cwd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"blender_ext {args[0]} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


@pytest.fixture(scope="module")
def built_zip(tmp_path_factory):
    out = tmp_path_factory.mktemp("ext")
    run_tool("validate", str(REPO))
    run_tool("build", "--source-dir", str(REPO), "--output-dir", str(out))
    zips = list(out.glob("bingrasp-*.zip"))
    assert len(zips) == 1, zips
    return zips[0]


def test_built_zip_holds_the_addon_and_nothing_else(built_zip):
    names = zipfile.ZipFile(built_zip).namelist()
    assert "blender_manifest.toml" in names and "__init__.py" in names
    assert "addon/__init__.py" in names and "common/library.py" in names
    assert any(n.startswith("schemas/") for n in names)
    tops = {n.split("/")[0] for n in names if "/" in n}
    assert not tops & EXCLUDED_TOP, f"build excludes failed: {sorted(tops & EXCLUDED_TOP)}"
    assert not [n for n in names if "__pycache__" in n or n.endswith((".pt", ".pth", ".onnx", ".zip"))]
    run_tool("validate", str(built_zip))


ENABLE_SCRIPT = r"""
import json, sys
import bpy
mod = "bl_ext.user_default.bingrasp"
out = {"enable": sorted(bpy.ops.preferences.addon_enable(module=mod))}
pkg = sys.modules[mod]
classes = pkg.addon.CLASSES
out["classes"] = [c.__name__ for c in classes]
out["registered_after_enable"] = [c.__name__ for c in classes if c.is_registered]
out["enabled"] = mod in bpy.context.preferences.addons
out["check_op"] = sorted(bpy.ops.bingrasp.check_interpreter(python_path=sys.executable))
bpy.ops.preferences.addon_disable(module=mod)
out["registered_after_disable"] = [c.__name__ for c in classes if c.is_registered]
out["types_after_disable"] = [c.__name__ for c in classes if hasattr(bpy.types, c.__name__)]
out["has_operator_after_disable"] = hasattr(bpy.ops.bingrasp, "check_interpreter") and "check_interpreter" in dir(bpy.ops.bingrasp)
print("RESULT " + json.dumps(out), flush=True)
if bpy.app.version < (4, 3, 0):
    import os
    os._exit(0)  # bpy 4.2's module build crashes at interpreter teardown (see tests/blender/conftest.py)
"""


def test_zip_installs_enables_and_disables_cleanly(built_zip, tmp_path):
    user = tmp_path / "blender_user"
    repo_dir = user / "extensions" / "user_default"
    repo_dir.mkdir(parents=True)
    run_tool("install-files", "--local-dir", str(repo_dir), str(built_zip))
    assert (repo_dir / "bingrasp" / "blender_manifest.toml").is_file()
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(user))
    proc = subprocess.run([sys.executable, "-c", ENABLE_SCRIPT], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    lines = [line for line in proc.stdout.splitlines() if line.startswith("RESULT ")]
    assert proc.returncode == 0 and lines, proc.stdout + proc.stderr
    result = json.loads(lines[-1][len("RESULT ") :])
    assert result["enable"] == ["FINISHED"] and result["enabled"]
    assert result["classes"] and result["registered_after_enable"] == result["classes"]
    assert result["check_op"] == ["FINISHED"]
    assert result["registered_after_disable"] == []
    assert result["types_after_disable"] == []
