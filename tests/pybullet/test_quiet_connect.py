"""PyBullet's ``argv[0]=`` line never reaches stdout (it broke --progress-json lines; issue 18, case 6)."""

import json
import subprocess
import sys

SCRIPT = """
import json
from bingrasp.sim.config import TrialPhysicsConfig
from bingrasp.sim.gripper import PANDA, write_urdf
from bingrasp.sim.world import GraspWorld
import tempfile, pathlib
urdf = write_urdf(PANDA, pathlib.Path(tempfile.mkdtemp()))
print(json.dumps({"event": "before"}), flush=True)
for _ in range(3):
    GraspWorld(PANDA, TrialPhysicsConfig(), str(urdf)).close()
    print(json.dumps({"event": "world"}))
from bingrasp.sim.picking.world import PickingConfig, PickingWorld
PickingWorld(PickingConfig(), pathlib.Path(tempfile.mkdtemp())).close()
print(json.dumps({"event": "picking"}))
"""


def test_worlds_print_nothing_on_stdout_but_what_the_caller_prints():
    proc = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert [json.loads(line)["event"] for line in lines] == ["before", "world", "world", "world", "picking"], proc.stdout
    assert "argv[0]=" not in proc.stdout


def test_importing_the_simulation_prints_nothing():
    code = "import bingrasp.sim.world, bingrasp.sim.picking.world, bingrasp.sim.picking.plan_view"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "" and proc.stderr == ""  # no "pybullet build time: ..." line
