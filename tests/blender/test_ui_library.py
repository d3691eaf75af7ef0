"""The grasp library panel's operators on a hand-made library (bpy background mode)."""

import json

import bpy
import numpy as np
import pytest

from bingrasp.addon import library_browser, session
from tests.library_fixture import write_cube_library

pytestmark = pytest.mark.usefixtures("registered_addon")


@pytest.fixture
def library(tmp_path):
    return write_cube_library(tmp_path / "library")


@pytest.mark.compat
def test_load_library_lists_objects_and_grasps(library):
    settings = bpy.context.scene.bingrasp
    settings.library_dir = str(library)
    assert bpy.ops.bingrasp.load_library() == {"FINISHED"}
    assert [o.object_id for o in settings.objects] == ["cube_40mm"]
    assert settings.objects[0].num_grasps == 3
    assert settings.objects[0].mean_quality == pytest.approx(0.5)
    assert [g.grasp_id for g in settings.grasps] == ["cube_40mm-g0000", "cube_40mm-g0001", "cube_40mm-g0002"]
    assert settings.grasps[1].quality == pytest.approx(0.5)
    assert settings.grasps[0].width_mm == pytest.approx(40.0)
    assert settings.grasps[0].n_trials == 10


@pytest.mark.compat
def test_bad_library_folder_reports_instead_of_raising(tmp_path, capfd):
    settings = bpy.context.scene.bingrasp
    settings.library_dir = str(tmp_path / "nowhere")
    assert bpy.ops.bingrasp.load_library() == {"CANCELLED"}
    assert len(settings.objects) == 0
    assert "nowhere does not exist" in capfd.readouterr().out
    (tmp_path / "corrupt").mkdir()
    (tmp_path / "corrupt" / "index.json").write_text("{ broken")
    settings.library_dir = str(tmp_path / "corrupt")
    assert bpy.ops.bingrasp.load_library() == {"CANCELLED"}
    assert "corrupt JSON" in capfd.readouterr().out


def test_add_to_scene_and_show_grasps(library):
    settings = bpy.context.scene.bingrasp
    settings.library_dir = str(library)
    bpy.ops.bingrasp.load_library()
    assert bpy.ops.bingrasp.add_to_scene() == {"FINISHED"}
    obj = next(o for o in bpy.context.scene.objects if o.get(library_browser.OBJECT_ID_PROP) == "cube_40mm")
    assert len(obj.data.vertices) == 8
    verts = np.array([v.co for v in obj.data.vertices])
    np.testing.assert_allclose(verts.min(axis=0), [-0.02] * 3, atol=1e-6)  # axes kept as in the file
    obj.location = (0.1, 0.2, 0.3)
    bpy.context.view_layer.update()

    assert bpy.ops.bingrasp.show_grasps(show=True) == {"FINISHED"}
    overlay = session.current().overlay
    assert overlay.active
    assert overlay.positions.shape == (3 * 8, 3)  # 4 segments (8 vertices) per grasp glyph
    # a glyph's first finger starts at the pad: grasp origin - width/2 along the closing axis, moved with the object;
    # the selected grasp (the first) is drawn 1.5 times as large
    np.testing.assert_allclose(overlay.positions[0], [0.1, 0.2 - 1.5 * 0.02, 0.3], atol=1e-6)
    h = 0.02 * np.sqrt(0.5)  # second grasp: jaw yawed by 45 degrees
    np.testing.assert_allclose(overlay.positions[8], [0.1 + h, 0.2 - h, 0.3], atol=1e-6)

    settings.min_quality = 0.4
    bpy.ops.bingrasp.show_grasps(show=True)
    assert overlay.positions.shape == (2 * 8, 3)
    assert bpy.ops.bingrasp.show_grasps(show=False) == {"FINISHED"}
    assert not overlay.active and len(overlay.positions) == 0


def test_reachability_colours(library):
    settings = bpy.context.scene.bingrasp
    settings.library_dir = str(library)
    bpy.ops.bingrasp.load_library()
    bpy.ops.bingrasp.add_to_scene()
    obj = next(o for o in bpy.context.scene.objects if o.get(library_browser.OBJECT_ID_PROP))
    obj[library_browser.REACHABILITY_PROP] = json.dumps(
        {"cube_40mm-g0000": None, "cube_40mm-g0001": "blocked_by_wall", "cube_40mm-g0002": None}
    )
    bpy.context.view_layer.objects.active = obj
    bpy.ops.bingrasp.load_grasps()
    assert [g.reachable for g in settings.grasps] == [True, False, True]
    assert settings.grasps[1].reason == "blocked_by_wall"
    settings.colour_by_reason = True
    bpy.ops.bingrasp.show_grasps(show=True)
    colours = session.current().overlay.colours
    assert tuple(colours[8]) == pytest.approx((0.9, 0.1, 0.1, 1.0))  # wall-red for the second grasp


@pytest.mark.compat
def test_simulation_with_bad_interpreter_reports(tmp_path, capfd):
    assert bpy.ops.bingrasp.run_simulation() == {"CANCELLED"}  # no interpreter set: a report, not an exception
    assert "no interpreter set" in capfd.readouterr().out


def test_export_selected_objects_as_obj(tmp_path):
    from bingrasp.addon import mesh_io

    bpy.ops.mesh.primitive_cube_add(size=0.05)
    cube = bpy.context.active_object
    cube.scale = (2.0, 1.0, 1.0)
    bpy.context.view_layer.update()
    (path,) = mesh_io.export_mesh_objects([cube], tmp_path)
    lines = path.read_text().splitlines()
    verts = np.array([[float(x) for x in line.split()[1:]] for line in lines if line.startswith("v ")])
    faces = [line for line in lines if line.startswith("f ")]
    assert len(verts) == 8 and len(faces) == 12
    np.testing.assert_allclose(verts.max(axis=0), [0.05, 0.025, 0.025], atol=1e-6)
