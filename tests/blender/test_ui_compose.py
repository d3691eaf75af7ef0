"""The Composition panel's Compose Bin and Check Reachability on a small bin (bpy background mode).

Known answers: Compose Bin builds the farm's scene i into its own collection and
replaces the last bin; Check Reachability gives the farm's verdicts on an untouched bin
and the geometric answer after objects were moved by hand.
"""

import json

import bpy
import numpy as np
import pytest
from mathutils import Matrix

from bingrasp.addon import compose, session
from bingrasp.addon.library_browser import REACHABILITY_PROP
from bingrasp.common.dataset_layout import load_annotation
from bingrasp.scene.glyphs import REASON_COLOURS

from .composition_helpers import NO_PACKAGING, UPRIGHT, bin_collection, by_category, panel_with
from .fixtures import FAST, write_cube_library

pytestmark = pytest.mark.usefixtures("registered_addon")


@pytest.fixture(scope="module")
def cube_library(tmp_path_factory):
    return write_cube_library(tmp_path_factory.mktemp("lib"))


# ------------------------------------------------------------------ compose
@pytest.mark.compat
def test_compose_bin_builds_into_its_collection_and_replaces_the_last_bin(cube_library):
    bpy.ops.mesh.primitive_monkey_add(location=(3.0, 0.0, 0.0))
    user = bpy.context.active_object
    # no distractors either: both bins then hold the same number of meshes
    panel = panel_with(cube_library, FAST + NO_PACKAGING + ["distractors.inside_count=[0, 0]", "distractors.outside_count=[0, 0]"])
    assert bpy.ops.bingrasp.compose_bin() == {"FINISHED"}
    objects = by_category("object")
    assert len(objects) == 3 and len(by_category("carrier")) == 1 and len(by_category("ground")) == 1
    assert all(o["bingrasp_object_id"] == "cube" and o["bingrasp_library"] == str(cube_library) for o in objects)
    assert bpy.context.scene.camera.name in bin_collection().objects
    meshes = len(bpy.data.meshes)
    panel.scene_index = 1
    assert bpy.ops.bingrasp.compose_bin() == {"FINISHED"}
    assert len(by_category("object")) == 3 and len(by_category("carrier")) == 1
    assert len(bpy.data.meshes) == meshes and len([o for o in bpy.data.objects if o.type == "CAMERA"]) == 1  # nothing left of the last bin
    assert user.name in bpy.context.scene.collection.objects and tuple(user.location) == (3.0, 0.0, 0.0)
    assert bpy.context.scene.rigidbody_world is None


@pytest.mark.compat
def test_compose_refuses_a_scene_with_its_own_rigid_body_world(cube_library, capfd):
    panel_with(cube_library, FAST)
    bpy.ops.rigidbody.world_add()
    assert bpy.ops.bingrasp.compose_bin() == {"CANCELLED"}
    assert "has a rigid body world of its own" in capfd.readouterr().out
    assert bpy.context.scene.rigidbody_world is not None


# ------------------------------------------------------------------ reachability
@pytest.mark.compat
def test_check_reachability_follows_objects_moved_by_hand(cube_library):
    panel_with(cube_library, FAST + UPRIGHT + NO_PACKAGING)
    assert bpy.ops.bingrasp.compose_bin() == {"FINISHED"}
    a, b, c = by_category("object")
    carrier = by_category("carrier")[0]
    centre_z = carrier[compose.FLOOR_Z_PROP] + 0.02  # a cube resting on the carrier floor
    a.matrix_world = Matrix.Translation((0.0, 0.0, centre_z))
    b.matrix_world = Matrix.Translation((0.015, 0.0, centre_z + 0.041))  # on top of a, half a cube to +x
    c.matrix_world = Matrix.Translation((3.0, 0.0, 0.02))  # far outside the picture
    assert bpy.ops.bingrasp.check_reachability() == {"FINISHED"}
    ra, rc = (json.loads(o[REACHABILITY_PROP]) for o in (a, c))
    # fingers closing along x sweep down into b (before low_x's reach the floor); closing along y they pass b,
    # but b lies between the jaws
    assert ra == {
        "top_x": "blocked_by_object",
        "top_y": "target_covered",
        "side": "approach_outside_cone",
        "low_x": "blocked_by_object",
        "too_wide": "width_out_of_stroke",
    }
    assert rc["top_x"] == rc["top_y"] == rc["low_x"] == "out_of_view"
    settings = bpy.context.scene.bingrasp
    overlay = session.current().overlay
    assert settings.colour_by_reason and settings.show_grasps and overlay.active
    assert len(overlay.positions) == 3 * 5 * 8  # 3 cubes, 5 grasps, 8 line vertices each
    colours = {tuple(np.round(np.asarray(c, dtype=float), 3)) for c in overlay.colours}
    assert tuple(REASON_COLOURS["target_covered"]) in colours and tuple(REASON_COLOURS["out_of_view"]) in colours


def test_check_reachability_of_an_untouched_bin_gives_the_farms_verdicts(cube_library, tmp_path):
    panel = panel_with(cube_library, FAST + ["objects.total_count=[4, 5]"])
    panel.seed, panel.scene_index = 3, 1
    assert bpy.ops.bingrasp.compose_bin() == {"FINISHED"}
    bpy.ops.object.select_all(action="DESELECT")
    dup_source = by_category("object")[0]
    assert bpy.ops.bingrasp.check_reachability() == {"FINISHED"}
    ui = {(o[compose.INSTANCE_PROP], g): r for o in by_category("object") for g, r in json.loads(o[REACHABILITY_PROP]).items()}
    poses = {o[compose.INSTANCE_PROP]: np.array(o.matrix_world) for o in bin_collection().objects if o.get(compose.INSTANCE_PROP, 0) > 0}
    panel.out_dir, panel.start, panel.scene_count = str(tmp_path / "ds"), 1, 1
    assert bpy.ops.bingrasp.render_dataset() == {"FINISHED"}
    doc = load_annotation(tmp_path / "ds" / "scenes" / "scene_000001")
    farm = {(g["instance_id"], g["grasp_id"]): g["reason"] for g in doc["grasps"]}
    assert ui == farm and len(ui) >= 20
    for inst in doc["instances"]:  # Compose Bin built the farm's scene 1 of seed 3
        np.testing.assert_allclose(poses[inst["instance_id"]], inst["T_world_obj"], atol=1e-5)
    # an artist's duplicate (same custom properties) is a body of its own, not the same instance twice
    dup = dup_source.copy()
    dup.data = dup_source.data.copy()
    bin_collection().objects.link(dup)
    dup.matrix_world = Matrix.Translation((3.0, 0.0, 0.02))
    assert bpy.ops.bingrasp.check_reachability() == {"FINISHED"}
    assert set(json.loads(dup[REACHABILITY_PROP]).values()) <= {"out_of_view", "approach_outside_cone", "width_out_of_stroke"}
    assert json.loads(dup_source[REACHABILITY_PROP]) == {g: r for (i, g), r in farm.items() if i == dup_source[compose.INSTANCE_PROP]}
