"""The farm's reset between scenes (factory_once: factory settings at the start, then purge): nothing of the startup
file or of an earlier scene shows in a later one, and memory-cheap purging gives the same pictures as a fresh start."""

import bpy
import pytest

from bingrasp.addon.generator import generate_scene, prepare_run
from bingrasp.common.dataset_layout import scene_dirs
from bingrasp.scene.config import load_config

from .fixtures import FAST, write_cube_library

PICTURE = [item for item in FAST if not item.startswith("render.engine")] + ["render.preset='preview'"]


@pytest.fixture(scope="module")
def cube_library(tmp_path_factory):
    return write_cube_library(tmp_path_factory.mktemp("lib"))


def test_scene_after_others_renders_as_if_it_were_first_and_the_startup_cube_is_gone(tmp_path, cube_library):
    bpy.ops.mesh.primitive_cube_add(size=0.1, location=(0.0, 0.0, 0.35))  # an untagged object in view (bpy's startup file has a cube)
    cfg = load_config(None, PICTURE)
    ctx = prepare_run(cfg, cube_library, tmp_path / "run", 11)
    assert ctx.reset_mode == "purge" and not bpy.data.objects  # factory settings once, at the start
    for index in (0, 1, 2):
        generate_scene(ctx, index)
        assert not [o for o in bpy.data.objects if not o.get("bingrasp")]
    alone = prepare_run(cfg, cube_library, tmp_path / "alone", 11, reset_mode="factory")
    generate_scene(alone, 2)
    after, first = scene_dirs(tmp_path / "run")[-1], scene_dirs(tmp_path / "alone")[0]
    for name in ("rgb.png", "annotation.json", "instances.png", "depth.npy"):
        assert (after / name).read_bytes() == (first / name).read_bytes(), name
