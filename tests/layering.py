"""The layering rule of DESIGN.md as a check: who may import what.

Each top-level folder of the package is a side. A side may import third-party
modules only from its allow-list of heavy dependencies and other bingrasp sides only
from its list of neighbours. Imports inside functions count as well.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

BLENDER_MODULES = {
    "bpy",
    "bmesh",
    "mathutils",
    "gpu",
    "gpu_extras",
    "bpy_extras",
    "bl_ui",
    "bl_math",
    "blf",
    "aud",
    "idprop",
    "imbuf",
    "freestyle",
}
HEAVY = {
    "blender": BLENDER_MODULES,
    "pybullet": {"pybullet", "pybullet_data", "pybullet_utils", "pybullet_envs"},
    "torch": {"torch", "torchvision", "onnxruntime", "onnx"},
    "trimesh": {"trimesh", "embreex", "rtree", "manifold3d", "coacd", "skeletor"},
    "scipy": {"scipy", "sklearn"},
    "cv2": {"cv2", "pycocotools", "matplotlib"},
    "ray": {"ray", "openjd"},
}

# side -> (heavy groups it may import, bingrasp sides it may import)
RULES = {
    "common": (set(), {"common"}),
    "schemas": (set(), {"common"}),
    # the plain scene core: numpy and common/ only, so every side can use it
    "scene": (set(), {"scene", "common"}),
    "addon": ({"blender"}, {"addon", "scene", "common"}),
    "headless": ({"blender"}, {"headless", "addon", "scene", "common"}),
    "sim": ({"pybullet", "trimesh", "scipy", "cv2"}, {"sim", "scene", "common"}),
    "model": ({"torch", "cv2", "scipy"}, {"model", "scene", "common"}),
    "dataset": ({"cv2", "scipy"}, {"dataset", "scene", "common"}),
    "picking": ({"scipy", "cv2"}, {"picking", "sim", "model", "scene", "common", "dataset"}),
    # Ray tasks of the grasp simulation (sim/ in the workers) and of scene ranges (headless/generate.py as
    # subprocesses only: bpy never in a Ray worker, headless/ and addon/ never imported)
    "farm": ({"ray"}, {"farm", "sim", "scene", "common"}),
    # the root package modules (demo.py) drive sides through subprocesses or plain imports
    "": ({"cv2"}, {"addon", "scene", "common", "sim", "model", "dataset"}),
}
UNCHECKED = {"tests", "benchmarks", "scripts", ".venv", ".git", "build", "dist", "outputs"}
SIDES_IN_PACKAGE = {name for name in RULES if name}


@dataclass(frozen=True)
class Violation:
    path: str
    line: int
    module: str
    rule: str

    def __str__(self):
        return f"{self.path}:{self.line}: imports {self.module} ({self.rule})"


def _side_of(root: Path, path: Path) -> str | None:
    parts = path.relative_to(root).parts
    if parts[0].startswith(".venv") or parts[0] in UNCHECKED:
        return None
    return parts[0] if len(parts) > 1 else ""


def _imported_modules(tree: ast.AST, package_parts: list[str]):
    """(line, absolute module name) for each import, relative ones resolved against the package."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                yield node.lineno, node.module or ""
            else:
                base = package_parts[: len(package_parts) - node.level + 1]
                target = ["bingrasp", *base]
                if node.module:
                    target.append(node.module)
                    yield node.lineno, ".".join(target)
                else:
                    for alias in node.names:
                        yield node.lineno, ".".join(target + [alias.name])


def find_violations(root: str | Path) -> list[Violation]:
    """All imports under ``root`` (the repository) that break the layering rules."""
    root = Path(root).resolve()
    found = []
    for path in sorted(root.rglob("*.py")):
        side = _side_of(root, path)
        if side is None or side not in RULES:
            continue
        heavy_ok, sides_ok = RULES[side]
        rel_parts = list(path.relative_to(root).with_suffix("").parts)
        package_parts = rel_parts[:-1]
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for line, module in _imported_modules(tree, package_parts):
            top = module.split(".")[0]
            rel = str(path.relative_to(root))
            if top == "bingrasp":
                parts = module.split(".")
                target = parts[1] if len(parts) > 1 else ""
                if target in SIDES_IN_PACKAGE and target not in sides_ok:
                    found.append(Violation(rel, line, module, f"{side or 'root'}/ may import bingrasp sides {sorted(sides_ok)} only"))
                continue
            for group, names in HEAVY.items():
                if top in names and group not in heavy_ok:
                    found.append(Violation(rel, line, module, f"{group} is not allowed in {side or 'the package root'}/"))
    return found
