"""Checking the external Python interpreter that runs the grasp simulation (no bpy here).

Blender's own Python has neither pybullet nor trimesh, so the add-on starts the
simulation in another interpreter (preferences: "Simulation Python"). This module
asks that interpreter, in a subprocess with an argument list and a timeout, which of
the needed modules it can import.
"""

from __future__ import annotations

import json
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

REQUIRED_MODULES = ("numpy", "pybullet", "trimesh", "scipy", "sklearn", "bingrasp.sim")

_PROBE = """
import importlib, json, sys
found, missing = {}, {}
for name in sys.argv[1:]:
    try:
        mod = importlib.import_module(name)
        found[name] = str(getattr(mod, "__version__", "") or "")
    except Exception as err:
        missing[name] = f"{type(err).__name__}: {err}"
print(json.dumps({"python": sys.version.split()[0], "found": found, "missing": missing}))
"""


@dataclass
class InterpreterReport:
    """What an interpreter can import. ``ok`` is true when nothing required is missing."""

    path: str
    ok: bool
    python_version: str = ""
    found: dict = field(default_factory=dict)
    missing: dict = field(default_factory=dict)
    error: str = ""

    def summary(self) -> str:
        """One line for Blender's status bar."""
        if self.error:
            return f"Simulation Python {self.path}: {self.error}"
        if self.ok:
            return f"Simulation Python {self.path} (Python {self.python_version}) has everything the simulation needs"
        names = ", ".join(sorted(self.missing))
        return f"Simulation Python {self.path} lacks {names}; install them with: {self.path} -m pip install 'bingrasp[sim]'"


def check_interpreter(path: str, modules=REQUIRED_MODULES, timeout_s: float = 60.0) -> InterpreterReport:
    """Run ``path`` in a subprocess and report which of ``modules`` it imports."""
    exe = Path(path).expanduser()
    if not str(path).strip():
        return InterpreterReport(path=str(path), ok=False, error="no interpreter set; choose one in the add-on preferences")
    if not exe.is_file():
        return InterpreterReport(path=str(path), ok=False, error="file not found; choose a Python executable in the add-on preferences")
    try:
        proc = subprocess.run(
            [str(exe), "-c", _PROBE, *modules],
            capture_output=True,
            text=True,
            timeout=timeout_s,
            check=False,
        )
    except subprocess.TimeoutExpired:
        return InterpreterReport(path=str(path), ok=False, error=f"did not answer within {timeout_s:.0f} s")
    except OSError as err:
        return InterpreterReport(path=str(path), ok=False, error=f"cannot be started ({err.strerror or err})")
    try:
        answer = json.loads(proc.stdout.strip().splitlines()[-1])
    except (IndexError, json.JSONDecodeError):
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
        return InterpreterReport(path=str(path), ok=False, error=f"is not a working Python ({tail[0]})")
    return InterpreterReport(
        path=str(path),
        ok=not answer["missing"],
        python_version=answer["python"],
        found=answer["found"],
        missing=answer["missing"],
    )
