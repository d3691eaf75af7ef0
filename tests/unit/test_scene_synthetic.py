"""The one synthetic dataset maker (scene/synthetic.py): the generator's writer, schema-valid scenes, same seed same data."""

import hashlib
import json
import sqlite3

import numpy as np
import pytest

from bingrasp.common import frames, schemas
from bingrasp.common.dataset_layout import DATASET_META, INDEX_NAME, scene_dirs
from bingrasp.common.library import GraspLibrary
from bingrasp.scene import labels
from bingrasp.scene.dataset_writer import CONFIG_NAME, DatasetStoreError
from bingrasp.scene.synthetic import GENERATOR, SyntheticConfig, config_toml, make_dataset, top_down_plane
from bingrasp.scene.synthetic_raycast import Cylinder, cast

SMALL = {"width": 96, "height": 72}
MODES = {
    "tray_boxes": SyntheticConfig(scenes=2, seed=4, **SMALL),
    "tray_mixed": SyntheticConfig(scenes=2, seed=4, object_set="mixed", packaging=(2, 3), **SMALL),
    "plane_cylinders": SyntheticConfig(scenes=2, seed=4, carrier="plane", object_set="cylinders", camera_tilt_deg=(0.0, 0.0), **SMALL),
    "top_down_plane": top_down_plane(scenes=2, seed=4, focal_px=90.0, camera_distance_m=(0.6, 0.6), **SMALL),
}


def _files(root):
    """sha256 of every scene file and the run files, by relative path (the index is compared by its rows)."""
    out = {}
    for path in sorted(root.rglob("*")):
        if path.is_file() and path.name != INDEX_NAME:
            out[str(path.relative_to(root))] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    base = tmp_path_factory.mktemp("one_maker")
    return {name: make_dataset(base / name, cfg) for name, cfg in MODES.items()}


@pytest.mark.parametrize("name", sorted(MODES))
def test_every_scene_validates_and_is_written_like_the_generator_writes(made, name):
    root, cfg = made[name], MODES[name]
    folders = scene_dirs(root)
    assert len(folders) == cfg.scenes and not list((root / "scenes").glob(".tmp-*"))
    meta = json.loads((root / DATASET_META).read_text())
    assert meta["generator"] == GENERATOR and meta["seed"] == cfg.seed and meta["scene_count"] == cfg.scenes
    assert meta["config_sha256"] == hashlib.sha256(config_toml(cfg).encode()).hexdigest()  # DatasetStore.open_run wrote it
    assert (root / CONFIG_NAME).read_text() == config_toml(cfg)
    with sqlite3.connect(root / INDEX_NAME) as conn:
        assert sorted(r[0] for r in conn.execute("SELECT scene_id FROM scenes")) == [f.name for f in folders]
    lib = GraspLibrary(root / "library")
    for entry in lib.entries():
        schemas.validate(lib.load_object(entry.object_id), "grasp_library_object", entry.object_id)
    kinds = set()
    for folder in folders:
        doc = json.loads((folder / "annotation.json").read_text())
        schemas.validate(doc, "scene_annotation", str(folder))
        assert doc["labels"]["executable"] == labels.rule()  # labelled by scene/labels.label_executable
        assert all(isinstance(g["executable"], bool) for g in doc["grasps"]) and doc["grasps"]
        assert {"kind", "mass_kg", "material"} <= set(doc["instances"][0])  # scene/annotation.build_annotation's records
        kinds |= {i["kind"] for i in doc["instances"]}
        for name_ in ("rgb.png", "depth.npy", "depth_mm.png", "instances.png", "classes.png"):
            assert (folder / name_).is_file()
    assert any(k.startswith("cyl") for k in kinds) == (cfg.object_set != "boxes")
    assert ("carrier" in kinds) == (cfg.carrier == "tray")


def test_the_same_seed_gives_the_same_dataset_whatever_was_written_before(made, tmp_path):
    root, cfg = made["tray_mixed"], MODES["tray_mixed"]
    again = make_dataset(tmp_path / "again", cfg)
    assert _files(again) == _files(root)
    # scene 1 alone, in a folder that starts with it: the same bytes (each scene has its own stream)
    single = tmp_path / "single"
    make_dataset(single, cfg)
    for path in (single / "scenes" / "scene_000000").iterdir():
        path.unlink()
    (single / "scenes" / "scene_000000").rmdir()
    make_dataset(single, cfg)
    assert _files(single) == _files(root)
    other = make_dataset(tmp_path / "other", SyntheticConfig(**{**cfg.__dict__, "seed": cfg.seed + 1}))
    assert _files(other)["scenes/scene_000000/depth.npy"] != _files(root)["scenes/scene_000000/depth.npy"]


def test_a_folder_of_another_seed_is_refused(made):
    with pytest.raises(DatasetStoreError, match="another seed"):
        make_dataset(made["tray_boxes"], SyntheticConfig(scenes=2, seed=5, **SMALL))


def test_top_down_plane_keeps_objects_apart_under_a_camera_from_above(made):
    for folder in scene_dirs(made["top_down_plane"]):
        doc = json.loads((folder / "annotation.json").read_text())
        objects = [i for i in doc["instances"] if i["category"] == "object"]
        assert len(objects) >= 2 and not any(g["reason"] == "target_covered" for g in doc["grasps"])  # nothing rests on another
        T = np.asarray(doc["camera"]["T_world_cam"])
        assert T[2, 2] < -0.99  # optical axis within ~8 degrees of straight down
        assert any(g["reachable"] for g in doc["grasps"]) and any(g["executable"] for g in doc["grasps"])


def test_cylinder_ray_cast_known_depth():
    K = np.array([[100.0, 0, 32], [0, 100.0, 24], [0, 0, 1]])
    T_world_cam = np.diag([1.0, -1.0, -1.0, 1.0])
    T_world_cam[2, 3] = 1.0  # 1 m above the origin, looking down
    up = Cylinder(frames.make_transform(None, [0, 0, 0.05]), 0.05, 0.05, 3)  # cap at z = 0.1
    depth, ids, normals = cast(T_world_cam, K, 64, 48, [up], plane_half=(1.0, 1.0))
    assert ids[24, 32] == 3 and depth[24, 32] == pytest.approx(0.9) and normals[24, 32] == pytest.approx([0, 0, 1])
    # the cap spans u = 32 +- 100 * 0.05 / 0.9 = 32 +- 5.56 along the centre row: 12 pixels
    assert np.nonzero(ids[24] == 3)[0].tolist() == list(range(26, 38))
    lying = Cylinder(frames.make_transform(np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]]), [0, 0, 0.05]), 0.05, 0.2, 4)  # axis along x
    depth, ids, normals = cast(T_world_cam, K, 64, 48, [lying])
    assert ids[24, 32] == 4 and depth[24, 32] == pytest.approx(1.0 - 0.05 - np.sqrt(0.05**2 - 0.005**2 * depth[24, 32] ** 2), abs=1e-4)
    assert normals[24, 32] == pytest.approx([0, -0.005 * depth[24, 32] / 0.05, np.sqrt(1 - (0.005 * depth[24, 32] / 0.05) ** 2)], abs=1e-3)
    # 0.4 m long, its top 0.9 m away: |u + 0.5 - 32| / 100 * 0.9 <= 0.2, pixels 10 to 53
    assert np.nonzero(ids[24] == 4)[0].tolist() == list(range(10, 54))


def test_bad_options_are_named():
    for bad, field in (
        ({"carrier": "bin"}, "[synthetic] carrier"),
        ({"object_set": "spheres"}, "[synthetic] object_set"),
        ({"camera_tilt_deg": (30.0, 10.0)}, "[synthetic] camera_tilt_deg"),
        ({"focal_px": -1.0}, "[synthetic] focal_px"),
        ({"camera_distance_m": (0.05, 0.5)}, "[synthetic] camera_distance_m: 0.05 must be above 0.05"),
    ):
        with pytest.raises(ValueError) as err:
            SyntheticConfig(**bad)
        assert field in str(err.value)


def test_both_command_lines_write_through_the_one_maker(tmp_path):
    from bingrasp.dataset.cli import main as dataset_main
    from bingrasp.model.cli import main as model_main

    assert dataset_main(["synthetic", str(tmp_path / "d"), "--scenes", "1", "--width", "64", "--height", "48", "--carrier", "plane"]) == 0
    direct = make_dataset(tmp_path / "direct", SyntheticConfig(scenes=1, width=64, height=48, carrier="plane"))
    assert _files(tmp_path / "d") == _files(direct)
    assert model_main(["synth", str(tmp_path / "m"), "--scenes", "1", "--width", "64", "--height", "48", "--focal", "60"]) == 0
    direct = make_dataset(tmp_path / "direct_m", top_down_plane(scenes=1, width=64, height=48, focal_px=60.0))
    assert _files(tmp_path / "m") == _files(direct)
    assert dataset_main(["synthetic", str(tmp_path / "d"), "--scenes", "1", "--seed", "3"]) == 1  # another run's folder: refused


def test_the_default_preset_draws_what_the_former_dataset_maker_drew(tmp_path):
    """Known answers written by dataset/synthetic.py (removed) for this config: the merge changed no scene of it."""
    root = make_dataset(tmp_path / "ds", SyntheticConfig(scenes=1, width=128, height=96, seed=11))
    doc = json.loads((root / "scenes" / "scene_000000" / "annotation.json").read_text())
    got = [(i["instance_id"], i["object_id"], i["visible_pixels"]) for i in doc["instances"]]
    assert got == [(1, None, 8564), (2, "box_small", 125), (3, "box_flat", 146), (4, "box_small", 122), (5, None, 24)]
    reasons = [g["reason"] for g in doc["grasps"]]
    assert len(reasons) == 36 and reasons.count(None) == 6 and reasons.count("approach_outside_cone") == 26
    assert reasons.count("width_out_of_stroke") == 4
