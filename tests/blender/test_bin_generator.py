"""Whole scenes: schema-valid output, grasp centres on their masks with matching depth, determinism, kill and resume."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from bingrasp.addon.generator import generate_scene, prepare_run  # noqa: E402
from bingrasp.common import (  # noqa: E402
    dataset_index,
    png,  # noqa: E402
    schemas,
)
from bingrasp.common.dataset_layout import load_annotation, load_depth, scene_dirs  # noqa: E402
from bingrasp.scene.config import load_config  # noqa: E402

from .fixtures import CUBE, FAST, write_cube_library  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
SCRIPT = REPO / "headless" / "generate.py"


@pytest.fixture(scope="module")
def cube_library(tmp_path_factory):
    return write_cube_library(tmp_path_factory.mktemp("lib"))


def _files_equal(a: Path, b: Path, names=("depth.npy", "instances.png", "classes.png", "depth_mm.png", "annotation.json")):
    return all((a / n).read_bytes() == (b / n).read_bytes() for n in names)


def test_upright_cubes_reachable_grasp_centre_is_on_its_mask_and_depth_matches(tmp_path, cube_library):
    cfg = load_config(
        None,
        FAST
        + [
            "objects.orientation='upright'",
            "objects.count_per_object=[3, 3]",
            "packaging.kinds=['crumpled']",
            "packaging.crumpled_count=[0, 0]",
            "camera.tilt_deg=0.0",
            "camera.yaw_deg=0.0",
            "carrier.draft_deg=0.0",
        ],
    )
    ctx = prepare_run(cfg, cube_library, tmp_path / "ds", 3)
    checked = 0
    for index in range(2):
        generate_scene(ctx, index)
        scene = tmp_path / "ds" / "scenes" / f"scene_{index:06d}"
        doc = load_annotation(scene)
        schemas.validate(doc, schemas.SCENE_ANNOTATION, str(scene))
        fill = doc["fill"]  # from the settled poses: released above the rim, the cubes now lie inside
        assert fill["objects"] == 3 and 0.0 < fill["height_fraction"] < 1.0 and "target_volume_fraction" not in fill
        assert fill["volume_fraction"] == pytest.approx(3 * CUBE**3 / fill["inner_volume_m3"], rel=1e-6)
        depth = load_depth(scene, doc)
        mask = png.read_png(scene / "instances.png")
        for g in doc["grasps"]:
            if not g["reachable"]:
                continue
            u, v = (int(np.floor(x)) for x in g["rect"]["center_px"])
            assert mask[v, u] == g["instance_id"], g
            z_grasp = g["T_cam_grasp"][2][3]
            # a top grasp through the cube's centre, camera straight down: the top face is half a cube nearer
            assert depth[v, u] == pytest.approx(z_grasp - CUBE / 2, abs=0.002), g
            # the opening is the chord between the projected pads: a settled cube tilts a few microradians
            assert g["rect"]["width_px"] == pytest.approx(CUBE * doc["camera"]["K"][0][0] / z_grasp, rel=1e-4)
            checked += 1
        reasons = {g["grasp_id"]: g["reason"] for g in doc["grasps"]}
        assert reasons["side"] == "approach_outside_cone" and reasons["too_wide"] == "width_out_of_stroke"
    assert checked >= 2


def test_same_seed_gives_identical_annotations_depth_and_masks(tmp_path, cube_library):
    cfg = load_config(None, FAST)
    runs = []
    for name in ("a", "b"):
        ctx = prepare_run(cfg, cube_library, tmp_path / name, 11)
        for index in (0, 1):
            generate_scene(ctx, index)
        runs.append(tmp_path / name / "scenes")
    for index in (0, 1):
        sid = f"scene_{index:06d}"
        assert _files_equal(runs[0] / sid, runs[1] / sid), sid
    assert (runs[0] / "scene_000000" / "depth.npy").read_bytes() != (runs[0] / "scene_000001" / "depth.npy").read_bytes()


@pytest.mark.compat
def test_builtin_default_dataset_matches_the_schema(tmp_path):
    """The CLI with only --out (plus a tiny render) writes a schema-valid dataset on the built-in library, RGB included."""
    from bingrasp.headless.cli import main

    out = tmp_path / "default"
    code = main(
        [
            "--out",
            str(out),
            "--scenes",
            "1",
            "--no-progress",
            "--set",
            "render.samples=1",
            "--set",
            "render.denoise=false",
            "--set",
            "camera.resolution_scale=0.25",
        ]
    )
    assert code == 0
    (scene,) = scene_dirs(out)
    doc = load_annotation(scene)
    schemas.validate(doc, schemas.SCENE_ANNOTATION, str(scene))
    rgb = png.read_png(scene / "rgb.png")
    assert rgb.shape == (120, 160, 3) and rgb.std() > 1.0  # a real picture, not a flat colour
    assert doc["library"]["simulated"] is False
    classes = png.read_png(scene / "classes.png")
    kinds = {i["category"] for i in doc["instances"]}
    assert "object" in kinds and "carrier" in kinds
    assert {c["name"] for c in doc["classes"]} >= {"background", "carrier", "packaging", "cube_40"}
    assert set(np.unique(classes).tolist()) <= {c["id"] for c in doc["classes"]}
    conn = dataset_index.open_index(out / "index.sqlite")
    assert conn.execute("SELECT count(*) FROM grasps").fetchone()[0] == len(doc["grasps"])
    conn.close()


def _run(out, library, scenes, extra=()):
    cmd = [
        sys.executable,
        str(SCRIPT),
        "--out",
        str(out),
        "--library",
        str(library),
        "--scenes",
        str(scenes),
        "--seed",
        "5",
        "--no-progress",
    ]
    for item in FAST:
        cmd += ["--set", item]
    return cmd + list(extra)


def test_killed_run_resumes_with_no_scene_missing_doubled_or_half_written(tmp_path, cube_library):
    n = 8  # enough scenes that the kill lands mid-run even when scenes are fast
    clean = tmp_path / "clean"
    assert subprocess.run(_run(clean, cube_library, n), capture_output=True, timeout=300).returncode == 0
    out = tmp_path / "killed"
    proc = subprocess.Popen(_run(out, cube_library, n), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 240
    scenes = out / "scenes"
    # kill it while it works on a later scene: after the first one is complete
    while time.monotonic() < deadline and not (scenes / "scene_000001" / "annotation.json").exists():
        time.sleep(0.02)
    time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done_before = sorted(p.name for p in scenes.glob("scene_*"))
    assert 1 <= len(done_before) < n
    for p in scenes.glob("scene_*"):
        assert (p / "annotation.json").is_file()  # never a half-written scene under its final name
    rerun = subprocess.run(_run(out, cube_library, n), capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr[-2000:]
    assert f"{len(done_before)} already complete" in rerun.stdout
    names = sorted(p.name for p in scenes.iterdir())
    assert names == [f"scene_{i:06d}" for i in range(n)]  # no temporary folders left, none doubled
    for i in range(n):
        sid = f"scene_{i:06d}"
        assert _files_equal(scenes / sid, clean / "scenes" / sid), sid  # the same scenes as an uninterrupted run
    conn = dataset_index.open_index(out / "index.sqlite")
    assert sorted(r[0] for r in conn.execute("SELECT scene_id FROM scenes")) == [f"scene_{i:06d}" for i in range(n)]
    conn.close()


def test_shards_make_the_same_scenes_as_one_run(tmp_path, cube_library):
    from bingrasp.headless.cli import main

    base = ["--library", str(cube_library), "--scenes", "3", "--seed", "2", "--no-progress"] + [a for s in FAST for a in ("--set", s)]
    assert main(["--out", str(tmp_path / "one")] + base) == 0
    for shard in ("0/2", "1/2"):
        assert main(["--out", str(tmp_path / "sharded"), "--shard", shard] + base) == 0
    for i in range(3):
        sid = f"scene_{i:06d}"
        assert _files_equal(tmp_path / "one" / "scenes" / sid, tmp_path / "sharded" / "scenes" / sid)
    doc = json.loads((tmp_path / "sharded" / "dataset.json").read_text())
    assert doc["seed"] == 2


def test_a_rejected_scene_is_named_and_the_others_are_written(tmp_path, cube_library, monkeypatch, capsys):
    from bingrasp.addon import generator
    from bingrasp.headless.cli import main

    real = generator.generate_scene

    def rejecting(ctx, index, force=False):
        if index == 1:
            raise generator.SceneRejected("scene 1: 6 attempts broke the rules, last: instance 3 (cube) sticks 20.0 mm above the rim")
        return real(ctx, index, force=force)

    monkeypatch.setattr(generator, "generate_scene", rejecting)
    base = ["--library", str(cube_library), "--scenes", "3", "--seed", "2", "--no-progress"] + [a for s in FAST for a in ("--set", s)]
    assert main(["--out", str(tmp_path / "o")] + base) == 1
    out, err = capsys.readouterr()
    assert "2 scene(s) written, 0 already complete, 1 rejected, 0 failed" in out
    assert "rejected scenes (no layout kept the rules): 1;" in err and "the same seed draws the same scene" in err
    assert "scene 1: 6 attempts broke the rules" in out + err  # the reason, as the sampler gave it
    assert sorted(p.name for p in (tmp_path / "o" / "scenes").iterdir()) == ["scene_000000", "scene_000002"]
