"""One version: common/version.py, pyproject.toml and blender_manifest.toml agree, and nothing imports the package root for it."""

import ast
import tomllib
from pathlib import Path

from bingrasp.common.version import __version__

REPO = Path(__file__).resolve().parents[2]


def test_version_agrees_with_pyproject_and_manifest():
    assert tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"] == __version__
    assert tomllib.loads((REPO / "blender_manifest.toml").read_text())["version"] == __version__


def test_no_module_imports_the_package_root_for_the_version():
    offenders = []
    for path in REPO.rglob("*.py"):
        rel = path.relative_to(REPO)
        if rel.parts[0].startswith(".venv") or rel.parts[0] in ("tests", "build", "outputs") or len(rel.parts) == 1:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module is None and any(a.name == "__version__" for a in node.names):
                offenders.append(str(rel))
    assert offenders == []
