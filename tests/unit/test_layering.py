"""The layering rule holds for the repository, and the check catches planted violations."""

from pathlib import Path

import pytest

from tests.layering import find_violations

REPO = Path(__file__).resolve().parents[2]


def test_repository_respects_layering():
    violations = find_violations(REPO)
    assert violations == [], "\n".join(map(str, violations))


@pytest.mark.parametrize(
    "side, source, needle",
    [
        ("sim", "import torch\n", "torch"),
        ("model", "import pybullet as p\n", "pybullet"),
        ("common", "def f():\n    import bpy\n", "bpy"),
        ("addon", "from ..sim import trials\n", "bingrasp.sim"),
        ("addon", "import trimesh\n", "trimesh"),
        ("dataset", "from bingrasp.model import ggcnn\n", "bingrasp.model"),
    ],
)
def test_planted_violation_is_caught(tmp_path, side, source, needle):
    for name in ("common", "addon", "sim", "model", "dataset"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "__init__.py").write_text("")
    (tmp_path / side / "planted.py").write_text(source)
    violations = find_violations(tmp_path)
    assert len(violations) == 1, violations
    assert violations[0].path == f"{side}/planted.py"
    assert needle in violations[0].module


def test_allowed_imports_pass(tmp_path):
    (tmp_path / "addon").mkdir()
    (tmp_path / "addon" / "ok.py").write_text("import bpy\nimport numpy\nfrom ..common import frames\n")
    (tmp_path / "sim").mkdir()
    (tmp_path / "sim" / "ok.py").write_text("import pybullet\nimport trimesh\nfrom bingrasp.common import library\n")
    assert find_violations(tmp_path) == []
