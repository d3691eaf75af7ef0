"""Write the broken inputs of tests/corpus/ (run once; the files are committed).

    python -m tests.corpus.make_corpus

Deterministic: the same files every time. What each input should give is in
cases.toml; tests/unit/test_bad_input_corpus.py runs them.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np

from tests.library_fixture import CUBE_OBJ, write_cube_library

HERE = Path(__file__).resolve().parent


def _box_obj(size) -> str:
    """An OBJ box centred on the origin, ``size`` (x, y, z) in the file's own numbers."""
    sx, sy, sz = (s / 2 for s in size)
    v = [(-sx, -sy, -sz), (sx, -sy, -sz), (sx, sy, -sz), (-sx, sy, -sz), (-sx, -sy, sz), (sx, -sy, sz), (sx, sy, sz), (-sx, sy, sz)]
    faces = [
        (1, 3, 2),
        (1, 4, 3),
        (5, 6, 7),
        (5, 7, 8),
        (1, 2, 6),
        (1, 6, 5),
        (2, 3, 7),
        (2, 7, 6),
        (3, 4, 8),
        (3, 8, 7),
        (4, 1, 5),
        (4, 5, 8),
    ]
    return "".join(f"v {x:g} {y:g} {z:g}\n" for x, y, z in v) + "".join(f"f {a} {b} {c}\n" for a, b, c in faces)


def meshes(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "random_bytes.obj").write_bytes(np.random.default_rng(18).integers(0, 256, 600, dtype=np.uint8).tobytes())
    (out / "single_triangle.obj").write_text("v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nf 1 2 3\n")
    (out / "a_folder.obj").mkdir(exist_ok=True)
    (out / "a_folder.obj" / "README").write_text("a folder named like a mesh\n")
    (out / "one_mm_cube.obj").write_text(_box_obj((0.001, 0.001, 0.001)))  # 1 mm in metres: too small in any unit
    (out / "box_in_metres.obj").write_text(_box_obj((0.05, 0.03, 0.02)))  # run with --unit mm: 1000x too small
    (out / "box_in_millimetres.obj").write_text(_box_obj((50, 30, 20)))  # run as metres: 1000x too large
    (out / "empty.stl").write_bytes(b"")
    (out / "nan_vertex.obj").write_text(_box_obj((0.05, 0.03, 0.02)).replace("v -0.025 -0.015 -0.01", "v nan -0.015 -0.01", 1))
    (out / "cube.obj").write_text(CUBE_OBJ.replace("-0.02", "-0.021"))  # another cube than builtin:cube


def _two_object_library(root: Path) -> Path:
    """The 40 mm cube library of tests/library_fixture.py with a second object, cube_b."""
    write_cube_library(root)
    doc = json.loads((root / "objects" / "cube_40mm.json").read_text())
    doc = json.loads(json.dumps(doc).replace("cube_40mm", "cube_b"))
    shutil.copy(root / "meshes" / "cube_40mm.obj", root / "meshes" / "cube_b.obj")
    (root / "objects" / "cube_b.json").write_text(json.dumps(doc))
    index = json.loads((root / "index.json").read_text())
    entry = dict(index["objects"][0], object_id="cube_b", name="cube b", file="objects/cube_b.json")
    index["objects"].append(entry)
    (root / "index.json").write_text(json.dumps(index, indent=1))
    return root


def _edit(path: Path, change) -> None:
    doc = json.loads(path.read_text())
    change(doc)
    path.write_text(json.dumps(doc, indent=1))


def libraries(out: Path) -> None:
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    lib = _two_object_library(out / "index_wrong_type")
    _edit(lib / "index.json", lambda d: d["objects"][1].update(num_grasps="wide"))
    lib = _two_object_library(out / "object_wrong_type")
    _edit(lib / "objects" / "cube_b.json", lambda d: d["grasps"][0].update(width_m="wide"))
    lib = _two_object_library(out / "truncated_object")
    text = (lib / "objects" / "cube_b.json").read_text()
    (lib / "objects" / "cube_b.json").write_text(text[: len(text) // 2])
    lib = _two_object_library(out / "path_escape")
    _edit(lib / "objects" / "cube_b.json", lambda d: d["mesh"].update(path="../../../outside.obj"))
    lib = _two_object_library(out / "missing_mesh")
    (lib / "meshes" / "cube_b.obj").unlink()
    lib = _two_object_library(out / "holds_builtin_cube")
    text = (lib / "objects" / "cube_b.json").read_text().replace("cube_b", "cube")
    (lib / "objects" / "cube_b.json").unlink()
    (lib / "meshes" / "cube_b.obj").rename(lib / "meshes" / "cube.obj")
    doc = json.loads(text)
    doc["mesh"]["source"] = "builtin:cube"
    (lib / "objects" / "cube.json").write_text(json.dumps(doc))
    _edit(
        lib / "index.json", lambda d: d["objects"][1].update(object_id="cube", name="cube", file="objects/cube.json", source="builtin:cube")
    )


def configs(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "sim_unknown_key.toml").write_text("[trials]\nmax_trails = 30\n")
    (out / "sim_bad_value.toml").write_text('[trials]\nmax_trials = "many"\n')
    (out / "scene_unknown_key.toml").write_text("[camera]\nresolutoin_scale = 0.5\n")
    (out / "scene_bad_value.toml").write_text("[objects]\ntotal_count = [5, 2]\n")
    (out / "scene_not_toml.toml").write_text("[camera\nwidth = 640\n")
    (out / "export_bad_value.toml").write_text("[export]\npositive_min_quality = 2.0\n")


def depth(out: Path) -> None:
    """Depth images (metres unless said) a real camera pipeline can hand to `model predict`, all implausible."""
    out.mkdir(parents=True, exist_ok=True)
    h, w = 96, 128
    plane = np.full((h, w), 0.70, np.float32)
    plane[30:60, 40:80] = 0.64  # a box on a table
    np.save(out / "ok_plane.npy", plane)
    np.save(out / "all_zero.npy", np.zeros((h, w), np.float32))
    np.save(out / "all_nan.npy", np.full((h, w), np.nan, np.float32))
    np.save(out / "far_1e6_m.npy", np.full((h, w), 1e6, np.float32))
    np.save(out / "integer_mm.npy", np.round(plane * 1000).astype(np.uint16))
    np.save(out / "hw1.npy", plane[:, :, None])
    (out / "empty.npy").write_bytes(b"")


def models(out: Path) -> None:
    """Model folders `model export` / `model predict` are handed by mistake (no torch needed to read them here)."""
    import torch  # only to write the pickled-object file

    sidecar = {
        "format": "bingrasp.ggcnn_model",
        "version": "1.0",
        "weights": "model.pt",
        "network": "ggcnn",
        "normalisation": {"mode": "median", "offset_m": 0.0},
        "width_scale_px": 150.0,
    }
    if out.exists():
        shutil.rmtree(out)
    for name in ("not_a_checkpoint", "pickled_object", "empty_weights", "bad_json", "weights_is_folder", "no_network"):
        (out / name).mkdir(parents=True)
        (out / name / "model.json").write_text(json.dumps(sidecar, indent=1))
    (out / "not_a_checkpoint" / "model.pt").write_bytes(np.random.default_rng(7).integers(0, 256, 2000, dtype=np.uint8).tobytes())
    torch.save({"model": argparse.Namespace(lr=0.1)}, out / "pickled_object" / "model.pt")
    (out / "empty_weights" / "model.pt").write_bytes(b"")
    (out / "bad_json" / "model.json").write_text(json.dumps(sidecar)[:40])
    (out / "bad_json" / "model.pt").write_bytes(b"")
    (out / "weights_is_folder" / "model.pt").mkdir()
    (out / "weights_is_folder" / "model.pt" / "README").write_text("a folder named model.pt\n")
    (out / "no_network" / "model.json").write_text(json.dumps({**sidecar, "network": 3}))
    (out / "no_network" / "model.pt").write_bytes(b"")


def main() -> None:
    meshes(HERE / "meshes")
    libraries(HERE / "libraries")
    configs(HERE / "configs")
    depth(HERE / "depth")
    models(HERE / "models")


if __name__ == "__main__":
    main()
