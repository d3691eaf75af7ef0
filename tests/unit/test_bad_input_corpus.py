"""Every broken input of tests/corpus/ (cases.toml) gives its exit status and a message naming the
input (file, field) and the fix, with no traceback, and changes nothing already written (issue 18).

One parametrised test; a case that needs pybullet, torch or bpy is skipped without it. bpy cases
run as their own process (``python -m bingrasp.headless.generate``), the others in-process.
"""

from __future__ import annotations

import fnmatch
import hashlib
import importlib.util
import json
import logging
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

CORPUS = Path(__file__).resolve().parents[1] / "corpus"
CASES = tomllib.loads((CORPUS / "cases.toml").read_text(encoding="utf-8"))["case"]
REPO = CORPUS.parents[1]


def _params():
    out = []
    for case in CASES:
        marks = [pytest.mark.xfail(reason=case["xfail"], strict=False)] if case.get("xfail") else []
        out.append(pytest.param(case, id=case["id"], marks=marks))
    return out


# ---------------------------------------------------------------- fixtures, made once and copied per case
@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """Builders of the shared fixtures (dataset, labels_dataset, broken_library_dataset, model), each built once."""
    base = tmp_path_factory.mktemp("corpus_fixtures")
    cache: dict = {}

    def dataset() -> Path:
        from bingrasp.scene.synthetic import SyntheticConfig, make_dataset

        return make_dataset(base / "dataset", SyntheticConfig(scenes=2, width=160, height=120, seed=3))

    def labels_dataset() -> Path:
        out = base / "labels_dataset"
        shutil.copytree(build("dataset"), out)
        for ann in out.glob("scenes/*/annotation.json"):
            doc = json.loads(ann.read_text())
            (ann.parent / doc["files"].pop("rgb")).unlink()
            ann.write_text(json.dumps(doc))
        return out

    def broken_library_dataset() -> Path:
        out = base / "broken_library_dataset"
        shutil.copytree(build("dataset"), out)
        victim = sorted((out / "library" / "objects").glob("*.json"))[-1]
        victim.write_text(victim.read_text()[:100])
        return out

    def model() -> Path:
        import torch

        from bingrasp.model.checkpoint import save_model
        from bingrasp.model.networks import build as build_net

        torch.manual_seed(0)
        meta = {
            "network": "ggcnn",
            "normalisation": {"mode": "median", "offset_m": 0.0},
            "width_scale_px": 150.0,
            "input_scale": 1.0,
            "postprocess": {"threshold": 0.0, "min_distance": 10},
        }
        save_model(base / "model", build_net("ggcnn", 1), meta)
        return base / "model"

    builders = {"dataset": dataset, "labels_dataset": labels_dataset, "broken_library_dataset": broken_library_dataset, "model": model}

    def build(name: str) -> Path:
        if name not in cache:
            cache[name] = builders[name]()
        return cache[name]

    return build


# ---------------------------------------------------------------- running a command
def _in_process(argv: list[str]) -> int:
    tool, args = argv[0], argv[1:]
    if tool == "sim":
        from bingrasp.sim.cli import main
    elif tool == "dataset":
        from bingrasp.dataset.cli import main
    elif tool == "model":
        from bingrasp.model.cli import main

        logging.getLogger().handlers.clear()  # model's basicConfig then writes to this case's captured stderr
    elif tool == "generate":
        from bingrasp.headless.cli import main
    elif tool == "farm":
        from bingrasp.farm.cli import main
    else:
        raise ValueError(f"cases.toml: unknown tool {tool!r}")
    try:
        return int(main(args) or 0)
    except SystemExit as exc:
        if isinstance(exc.code, str):
            print(exc.code, file=sys.stderr)
            return 1
        return int(exc.code or 0)
    finally:
        if tool == "model":
            logging.getLogger().handlers.clear()


def _subprocess(argv: list[str]) -> tuple[int, str]:
    module = {"sim": "bingrasp.sim", "dataset": "bingrasp.dataset", "model": "bingrasp.model", "generate": "bingrasp.headless.generate"}[
        argv[0]
    ]
    proc = subprocess.run([sys.executable, "-m", module, *argv[1:]], capture_output=True, text=True, timeout=600, cwd=REPO)
    return proc.returncode, proc.stdout + proc.stderr


def _snapshot(root: Path) -> dict:
    return {p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest() for p in root.rglob("*") if p.is_file()}


def _field(doc, path: str):
    for part in path.split("/"):
        doc = doc[int(part)] if isinstance(doc, list) else doc[part]
    return doc


@pytest.mark.parametrize("case", _params())
def test_bad_input(case, tmp_path, made, capfd):
    for module in case.get("needs", []):
        if importlib.util.find_spec(module) is None:
            pytest.skip(f"needs {module}")
    source = CORPUS / case["input"]
    copy = tmp_path / source.name
    (shutil.copytree if source.is_dir() else shutil.copy)(source, copy)
    values = {"input": str(copy), "tmp": str(tmp_path), "corpus": str(CORPUS)}
    for name in case.get("fixtures", []):
        key = "model" if name == "model" else "dataset"
        shutil.copytree(made(name), tmp_path / key)
        values[key] = str(tmp_path / key)
    argv = [part.format(**values) for part in case["command"]]
    before = _snapshot(tmp_path)

    if case.get("subprocess"):
        code, output = _subprocess(argv)
    else:
        code = _in_process(argv)
        captured = capfd.readouterr()
        output = captured.out + captured.err

    expected = case["exit"]
    messages = case.get("message", [])
    if "ok_exit" in case and code == case["ok_exit"]:
        expected, messages = case["ok_exit"], case.get("ok_message", messages)
    if expected == "nonzero":
        assert code != 0, f"exit status 0, expected non-zero\n{output[-3000:]}"
    else:
        assert code == expected, f"exit status {code}, expected {expected}\n{output[-3000:]}"
    for text in messages:
        assert text in output, f"{text!r} not in the output:\n{output[-3000:]}"
    for text in ["Traceback"] + case.get("absent", []):
        assert text not in output, f"{text!r} in the output:\n{output[-3000:]}"

    after = _snapshot(tmp_path)
    may_change = case.get("may_change", [])
    for rel, digest in before.items():
        if any(fnmatch.fnmatch(rel, pattern) for pattern in may_change):
            continue
        assert after.get(rel) == digest, f"{rel} was {'changed' if rel in after else 'removed'}"
    for pattern in case.get("not_created", []):
        assert not list(tmp_path.glob(pattern)), f"{pattern} was created"
    if "json" in case:
        rel, path, value = case["json"]
        assert _field(json.loads((tmp_path / rel).read_text()), path) == value


def test_every_corpus_input_has_a_case():
    """A file added to the corpus without an expected outcome is a case nobody checks."""
    used = {c["input"] for c in CASES}
    ids = [c["id"] for c in CASES]
    assert len(ids) == len(set(ids))
    tops = {
        p.relative_to(CORPUS).as_posix()
        for kind in ("meshes", "libraries", "configs", "depth", "models")
        for p in (CORPUS / kind).iterdir()
    }
    assert not tops - used, f"corpus inputs without a case in cases.toml: {sorted(tops - used)}"
