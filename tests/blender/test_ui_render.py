"""The Composition panel's rendering: Render Preview and Render Dataset on a small bin (bpy background mode).

Known answers: a preview is an image of the bin at the asked size; Render Dataset writes n
complete scenes, leaves the user's file alone and continues a rerun; a cancelled run keeps
its complete scenes; the config Save Config wrote reproduces the UI's dataset on the farm
(headless/generate.py), file for file.
"""

import json

import bpy
import numpy as np
import pytest

from bingrasp.addon import compose

from .composition_helpers import panel_with
from .fixtures import FAST, write_cube_library

pytestmark = pytest.mark.usefixtures("registered_addon")


@pytest.fixture(scope="module")
def cube_library(tmp_path_factory):
    return write_cube_library(tmp_path_factory.mktemp("lib"))


# ------------------------------------------------------------------ rendering
@pytest.mark.compat
def test_render_preview_makes_an_image(cube_library, tmp_path, capfd):
    panel = panel_with(cube_library, FAST)
    assert bpy.ops.bingrasp.render_preview() == {"CANCELLED"}  # nothing composed: no camera
    assert "has no camera" in capfd.readouterr().out
    assert bpy.ops.bingrasp.compose_bin() == {"FINISHED"}
    panel.preview_preset, panel.preview_percentage, panel.preview_path = "preview", 50, str(tmp_path / "preview.png")
    assert bpy.ops.bingrasp.render_preview() == {"FINISHED"}
    image = bpy.data.images[compose.PREVIEW_IMAGE_NAME]
    assert tuple(image.size) == (80, 60) and (tmp_path / "preview.png").is_file()
    pixels = np.array(image.pixels[:]).reshape(60, 80, 4)
    assert pixels[..., :3].std() > 0.01  # a picture of the bin, not a flat colour
    assert bpy.context.scene.render.resolution_percentage == 100
    assert bpy.ops.bingrasp.render_preview() == {"FINISHED"}  # again: the same image, reloaded
    assert len([i for i in bpy.data.images if i.name.startswith(compose.PREVIEW_IMAGE_NAME)]) == 1


@pytest.mark.compat
def test_render_dataset_writes_n_complete_scenes_and_leaves_the_file_alone(cube_library, tmp_path):
    bpy.ops.mesh.primitive_cube_add()
    panel = panel_with(cube_library, FAST)
    panel.out_dir, panel.scene_count, panel.seed = str(tmp_path / "ds"), 2, 4
    assert bpy.ops.bingrasp.render_dataset() == {"FINISHED"}
    scenes = sorted((tmp_path / "ds" / "scenes").iterdir())
    assert [p.name for p in scenes] == ["scene_000000", "scene_000001"]
    assert all((p / "annotation.json").is_file() and (p / "depth.npy").is_file() for p in scenes)
    assert json.loads((tmp_path / "ds" / "dataset.json").read_text())["seed"] == 4
    assert [s.name for s in bpy.data.scenes] == ["Scene"] and [o.name for o in bpy.data.objects] == ["Cube"]
    assert not panel.running and panel.progress == pytest.approx(1.0)
    panel.scene_count = 3  # a rerun continues: two complete, one new
    assert bpy.ops.bingrasp.render_dataset() == {"FINISHED"}
    assert "2 already complete" in panel.message and len(list((tmp_path / "ds" / "scenes").iterdir())) == 3


@pytest.mark.compat
def test_a_cancelled_run_keeps_its_complete_scenes(cube_library, tmp_path):
    """What Esc does between scenes: the job is closed after the scenes made so far."""
    from bingrasp.addon.composition_operators import library_root, scene_config

    panel_with(cube_library, FAST)  # fills the panel settings the job reads
    job = compose.DatasetJob(scene_config(bpy.context), library_root(bpy.context), tmp_path / "ds", 0, 0, 3)
    assert job.step().status == "written"
    job.close()
    assert [s.name for s in bpy.data.scenes] == ["Scene"] and not bpy.data.objects
    assert [p.name for p in (tmp_path / "ds" / "scenes").iterdir()] == ["scene_000000"]


def test_a_saved_config_reproduces_the_ui_dataset_on_the_farm(cube_library, tmp_path):
    from bingrasp.headless.cli import main

    panel = panel_with(cube_library, FAST)
    panel.config.objects.total_count = (2, 3)
    panel.out_dir, panel.scene_count, panel.seed = str(tmp_path / "ui"), 2, 9
    assert bpy.ops.bingrasp.render_dataset() == {"FINISHED"}
    assert bpy.ops.bingrasp.save_config(filepath=str(tmp_path / "c.toml")) == {"FINISHED"}
    farm = tmp_path / "farm"
    assert (
        main(
            [
                "--out",
                str(farm),
                "--config",
                str(tmp_path / "c.toml"),
                "--library",
                str(cube_library),
                "--scenes",
                "2",
                "--seed",
                "9",
                "--no-progress",
            ]
        )
        == 0
    )
    for sid in ("scene_000000", "scene_000001"):
        for name in ("annotation.json", "depth.npy", "instances.png", "classes.png"):
            assert (tmp_path / "ui" / "scenes" / sid / name).read_bytes() == (farm / "scenes" / sid / name).read_bytes(), (sid, name)
    assert (tmp_path / "ui" / "config.toml").read_text() == (farm / "config.toml").read_text()
