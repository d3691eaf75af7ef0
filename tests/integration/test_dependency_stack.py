"""The pinned dependency stack imports and works in one interpreter (bpy 5.0.1 needs numpy<2)."""

import json
import subprocess
import sys

STACK_SCRIPT = r"""
import json
import numpy as np
import bpy, pybullet, trimesh, cv2, torch, scipy.spatial, sklearn.cluster

out = {"numpy": np.__version__}
bpy.ops.wm.read_factory_settings(use_empty=True)
mesh = bpy.data.meshes.new("tri")
mesh.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
out["bpy_polygons"] = len(mesh.polygons)

client = pybullet.connect(pybullet.DIRECT)
pybullet.setGravity(0, 0, -9.81, physicsClientId=client)
shape = pybullet.createCollisionShape(pybullet.GEOM_SPHERE, radius=0.05, physicsClientId=client)
body = pybullet.createMultiBody(baseMass=1.0, baseCollisionShapeIndex=shape, basePosition=[0, 0, 1], physicsClientId=client)
for _ in range(240):
    pybullet.stepSimulation(physicsClientId=client)
out["pybullet_z"] = pybullet.getBasePositionAndOrientation(body, physicsClientId=client)[0][2]
pybullet.disconnect(client)

out["trimesh_volume"] = float(trimesh.creation.box(extents=(0.1, 0.2, 0.3)).volume)
out["cv2_shape"] = list(cv2.resize(np.zeros((10, 20), np.float32), (40, 30)).shape)
conv = torch.nn.Conv2d(1, 2, 3, padding=1)
out["torch_shape"] = list(conv(torch.from_numpy(np.ones((1, 1, 8, 8), np.float32))).shape)
out["kmeans"] = int(sklearn.cluster.KMeans(2, n_init=1, random_state=0).fit(np.array([[0.0], [0.1], [5.0], [5.1]])).labels_.tolist().count(0))
print("RESULT " + json.dumps(out))
"""


def test_bpy_pybullet_trimesh_cv2_torch_work_together():
    proc = subprocess.run([sys.executable, "-c", STACK_SCRIPT], capture_output=True, text=True, timeout=600)
    lines = [line for line in proc.stdout.splitlines() if line.startswith("RESULT ")]
    assert proc.returncode == 0 and lines, proc.stdout[-3000:] + proc.stderr[-3000:]
    out = json.loads(lines[-1][7:])
    assert out["numpy"].startswith("1."), "bpy 5.0.1 needs numpy<2"
    assert out["bpy_polygons"] == 1
    assert abs(out["pybullet_z"] - (1.0 - 0.5 * 9.81 * 1.0**2)) < 0.5  # free fall for 1 s
    assert abs(out["trimesh_volume"] - 0.006) < 1e-9
    assert out["cv2_shape"] == [30, 40]
    assert out["torch_shape"] == [1, 2, 8, 8]
    assert out["kmeans"] == 2
