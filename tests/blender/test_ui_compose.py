"""The Composition panel's properties and operators on a small bin (bpy background mode).

Known answers: the properties hold a config exactly; Compose Bin builds the farm's
scene i; Check Reachability gives the farm's verdicts on an untouched bin and the
geometric answer after objects were moved by hand; Render Dataset writes the same
files as headless/generate.py with the config Save Config wrote.
"""

import json
import tomllib

import bpy
import numpy as np
import pytest
from mathutils import Matrix

from bingrasp.addon import compose, session
from bingrasp.addon.config_properties import _read, config_from_properties, config_to_properties
from bingrasp.addon.library_browser import REACHABILITY_PROP
from bingrasp.common.dataset_layout import load_annotation
from bingrasp.scene.config import SECTIONS, SceneConfig, load_config
from bingrasp.scene.glyphs import REASON_COLOURS

from .fixtures import FAST, write_cube_library

pytestmark = pytest.mark.usefixtures("registered_addon")

UPRIGHT = ["objects.orientation='upright'", "camera.tilt_deg=0.0", "camera.yaw_deg=0.0", "carrier.draft_deg=0.0"]
NO_PACKAGING = [
    "packaging.flips_count=[0, 0]",
    "packaging.crumpled_count=[0, 0]",
    "objects.count_per_object=[3, 3]",
    "objects.total_count=[3, 3]",
]

NON_DEFAULT = [
    "carrier.source='mesh'",
    "carrier.mesh_path='/data/carriers/klt.obj'",
    "carrier.mesh_scale_to_m=0.001",
    "carrier.footprints_m=[[0.5, 0.35], [0.3, 0.2]]",
    "carrier.height_m=[0.15, 0.15]",
    "carrier.colors=[[0.2, 0.3, 0.4]]",
    "objects.object_ids=['cube', 'bar']",
    "objects.counts={cube=[1, 4], bar=[0, 2]}",
    "objects.drop_height_m=[0.0125, 0.3]",
    "objects.collision_shape='MESH'",
    "objects.max_attempts=9",
    "physics.substeps=20",
    "physics.settle_speed_m_s=0.0042",
    "packaging.kinds=['crumpled']",
    "packaging.blocks_grasps=false",
    "lights.types=['POINT', 'SUN']",
    "lights.power_w=[5.5, 123.25]",
    "camera.intrinsics='custom'",
    "camera.fx=612.5",
    "camera.cx=318.25",
    "camera.resolution_scale=0.5",
    "render.preset='quick'",
    "render.samples=5",
    "render.view_transform='AgX'",
    "reachability.palm_size_m=[[0.0, 0.0, 0.0]]",
    "reachability.cone_half_angle_deg=30.5",
]


@pytest.fixture(scope="module")
def cube_library(tmp_path_factory):
    return write_cube_library(tmp_path_factory.mktemp("lib"))


def _panel(library=None, overrides=()):
    panel = bpy.context.scene.bingrasp_compose
    config_to_properties(load_config(None, list(overrides)), panel.config)
    if library is not None:
        panel.library_dir = str(library)
    return panel


def _snapshot(props) -> dict:
    """Every property value of the config groups, as Blender stores it."""
    return {(s, spec.name): _read(getattr(props, s), spec) for s in SECTIONS for spec in getattr(props, s).specs}


def _collection():
    return bpy.data.collections[compose.COLLECTION_NAME]


def _by_category(category):
    return sorted((o for o in _collection().objects if o.get(compose.CATEGORY_PROP) == category), key=lambda o: o.name)


# ------------------------------------------------------------------ properties <-> config
@pytest.mark.compat
@pytest.mark.parametrize("overrides", [[], NON_DEFAULT], ids=["defaults", "non_default"])
def test_properties_and_config_round_trip(overrides):
    config = load_config(None, overrides)
    props = bpy.context.scene.bingrasp_compose.config
    config_to_properties(config, props)
    assert config_from_properties(props) == config  # config -> properties -> config
    before = _snapshot(props)
    other = bpy.data.scenes.new("other").bingrasp_compose.config
    config_to_properties(config_from_properties(props), other)
    assert _snapshot(other) == before  # properties -> config -> properties


@pytest.mark.compat
def test_fresh_scene_properties_are_the_default_config_and_hand_edits_survive():
    props = bpy.context.scene.bingrasp_compose.config
    assert not props.initialised
    assert bpy.ops.bingrasp.reset_config(only_lists=True) == {"FINISHED"}
    assert config_from_properties(props) == SceneConfig()  # generated property defaults = dataclass defaults
    props.objects.drop_height_m = (0.02, 0.0425)
    props.carrier.colors.add().value = (0.5, 0.25, 0.125)
    props.render.preset = "final"  # a preset sets the keys it stands for
    assert (props.render.samples, props.render.denoise_quality) == (32, "HIGH")
    props.render.samples = 7  # ... which stay editable
    config = config_from_properties(props)
    assert config.objects.drop_height_m == (0.02, 0.0425)
    assert config.carrier.colors[-1] == (0.5, 0.25, 0.125)
    assert (config.render.preset, config.render.samples, config.render.max_bounces) == ("final", 7, 8)
    snap = _snapshot(props)
    config_to_properties(config, props)
    assert _snapshot(props) == snap


@pytest.mark.compat
def test_list_entries_are_added_and_removed_by_operators():
    props = bpy.context.scene.bingrasp_compose.config
    bpy.ops.bingrasp.reset_config()
    n = len(props.carrier.footprints_m)
    assert bpy.ops.bingrasp.config_item_add(section="carrier", field="footprints_m") == {"FINISHED"}
    assert tuple(props.carrier.footprints_m[-1].value) == tuple(props.carrier.footprints_m[-2].value)
    assert bpy.ops.bingrasp.config_item_add(section="objects", field="counts") == {"FINISHED"}
    props.objects.counts[0].key = "cube"
    assert config_from_properties(props).objects.counts == {"cube": (0, 3)}
    assert bpy.ops.bingrasp.config_item_remove(section="carrier", field="footprints_m", index=0) == {"FINISHED"}
    assert len(props.carrier.footprints_m) == n


@pytest.mark.compat
def test_bad_values_give_the_toml_error_as_a_report(cube_library, capfd):
    panel = _panel(cube_library, FAST)
    panel.config.carrier.height_m = (0.3, 0.2)
    assert bpy.ops.bingrasp.compose_bin() == {"CANCELLED"}
    assert "[carrier] height_m: low 0.3 is above high 0.2; write [low, high]" in capfd.readouterr().out
    panel.config.carrier.height_m = (0.2, 0.3)
    panel.config.lights.types = set()
    assert bpy.ops.bingrasp.render_preview() == {"CANCELLED"}
    assert "[lights] types: expected a non-empty list" in capfd.readouterr().out
    panel.config.lights.types = {"SPOT"}
    panel.config.objects.counts.add().key = ""
    assert bpy.ops.bingrasp.save_config(filepath="/tmp/never.toml") == {"CANCELLED"}
    assert "[objects] counts: a row has no name" in capfd.readouterr().out


@pytest.mark.compat
def test_bad_library_folder_reports_instead_of_raising(tmp_path, capfd):
    panel = _panel(None, FAST)
    assert bpy.ops.bingrasp.compose_bin() == {"CANCELLED"}
    assert "no grasp library folder set" in capfd.readouterr().out
    panel.library_dir = str(tmp_path / "nowhere")
    assert bpy.ops.bingrasp.compose_bin() == {"CANCELLED"}
    assert "nowhere does not exist" in capfd.readouterr().out
    panel.out_dir = str(tmp_path / "ds")
    assert bpy.ops.bingrasp.render_dataset() == {"CANCELLED"}
    assert "nowhere does not exist" in capfd.readouterr().out
    assert not (tmp_path / "ds").exists() and [s.name for s in bpy.data.scenes] == ["Scene"]
    assert bpy.ops.bingrasp.check_reachability() == {"CANCELLED"}
    assert "press Compose Bin first" in capfd.readouterr().out


# ------------------------------------------------------------------ compose
@pytest.mark.compat
def test_compose_bin_builds_into_its_collection_and_replaces_the_last_bin(cube_library):
    bpy.ops.mesh.primitive_monkey_add(location=(3.0, 0.0, 0.0))
    user = bpy.context.active_object
    # no distractors either: both bins then hold the same number of meshes
    panel = _panel(cube_library, FAST + NO_PACKAGING + ["distractors.inside_count=[0, 0]", "distractors.outside_count=[0, 0]"])
    assert bpy.ops.bingrasp.compose_bin() == {"FINISHED"}
    objects = _by_category("object")
    assert len(objects) == 3 and len(_by_category("carrier")) == 1 and len(_by_category("ground")) == 1
    assert all(o["bingrasp_object_id"] == "cube" and o["bingrasp_library"] == str(cube_library) for o in objects)
    assert bpy.context.scene.camera.name in _collection().objects
    meshes = len(bpy.data.meshes)
    panel.scene_index = 1
    assert bpy.ops.bingrasp.compose_bin() == {"FINISHED"}
    assert len(_by_category("object")) == 3 and len(_by_category("carrier")) == 1
    assert len(bpy.data.meshes) == meshes and len([o for o in bpy.data.objects if o.type == "CAMERA"]) == 1  # nothing left of the last bin
    assert user.name in bpy.context.scene.collection.objects and tuple(user.location) == (3.0, 0.0, 0.0)
    assert bpy.context.scene.rigidbody_world is None


@pytest.mark.compat
def test_compose_refuses_a_scene_with_its_own_rigid_body_world(cube_library, capfd):
    _panel(cube_library, FAST)
    bpy.ops.rigidbody.world_add()
    assert bpy.ops.bingrasp.compose_bin() == {"CANCELLED"}
    assert "has a rigid body world of its own" in capfd.readouterr().out
    assert bpy.context.scene.rigidbody_world is not None


# ------------------------------------------------------------------ reachability
@pytest.mark.compat
def test_check_reachability_follows_objects_moved_by_hand(cube_library):
    _panel(cube_library, FAST + UPRIGHT + NO_PACKAGING)
    assert bpy.ops.bingrasp.compose_bin() == {"FINISHED"}
    a, b, c = _by_category("object")
    carrier = _by_category("carrier")[0]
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
    panel = _panel(cube_library, FAST + ["objects.total_count=[4, 5]"])
    panel.seed, panel.scene_index = 3, 1
    assert bpy.ops.bingrasp.compose_bin() == {"FINISHED"}
    bpy.ops.object.select_all(action="DESELECT")
    dup_source = _by_category("object")[0]
    assert bpy.ops.bingrasp.check_reachability() == {"FINISHED"}
    ui = {(o[compose.INSTANCE_PROP], g): r for o in _by_category("object") for g, r in json.loads(o[REACHABILITY_PROP]).items()}
    poses = {o[compose.INSTANCE_PROP]: np.array(o.matrix_world) for o in _collection().objects if o.get(compose.INSTANCE_PROP, 0) > 0}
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
    _collection().objects.link(dup)
    dup.matrix_world = Matrix.Translation((3.0, 0.0, 0.02))
    assert bpy.ops.bingrasp.check_reachability() == {"FINISHED"}
    assert set(json.loads(dup[REACHABILITY_PROP]).values()) <= {"out_of_view", "approach_outside_cone", "width_out_of_stroke"}
    assert json.loads(dup_source[REACHABILITY_PROP]) == {g: r for (i, g), r in farm.items() if i == dup_source[compose.INSTANCE_PROP]}


# ------------------------------------------------------------------ rendering
@pytest.mark.compat
def test_render_preview_makes_an_image(cube_library, tmp_path, capfd):
    panel = _panel(cube_library, FAST)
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
    panel = _panel(cube_library, FAST)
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

    _panel(cube_library, FAST)  # fills the panel settings the job reads
    job = compose.DatasetJob(scene_config(bpy.context), library_root(bpy.context), tmp_path / "ds", 0, 0, 3)
    assert job.step().status == "written"
    job.close()
    assert [s.name for s in bpy.data.scenes] == ["Scene"] and not bpy.data.objects
    assert [p.name for p in (tmp_path / "ds" / "scenes").iterdir()] == ["scene_000000"]


# ------------------------------------------------------------------ the farm
@pytest.mark.compat
def test_save_config_round_trips_through_load_config(tmp_path, cube_library):
    panel = _panel(cube_library, NON_DEFAULT)
    panel.seed, panel.scene_count = 7, 25
    path = tmp_path / "farm.toml"
    assert bpy.ops.bingrasp.save_config(filepath=str(path)) == {"FINISHED"}
    assert load_config(path) == config_from_properties(panel.config)
    text = path.read_text()
    assert f"--config {path} --library {cube_library} --seed 7 --scenes 25" in text
    tomllib.loads(text)
    other = bpy.data.scenes.new("other")
    with bpy.context.temp_override(scene=other):
        assert bpy.ops.bingrasp.load_config(filepath=str(path)) == {"FINISHED"}
    assert _snapshot(other.bingrasp_compose.config) == _snapshot(panel.config)


def test_a_saved_config_reproduces_the_ui_dataset_on_the_farm(cube_library, tmp_path):
    from bingrasp.headless.cli import main

    panel = _panel(cube_library, FAST)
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


# ------------------------------------------------------------------ drawing
class _Layout:
    """Records what a panel draws; every property and operator it names must exist."""

    def __init__(self, log):
        self.log = log
        self.use_property_split = self.use_property_decorate = self.active = False
        self.scale_y = 1.0

    def row(self, **_):
        return self

    column = box = row

    def label(self, **_):
        pass

    def prop(self, data, name, **_):
        assert name in data.bl_rna.properties, name
        self.log.append(name)

    def operator(self, idname, **_):
        module, name = idname.split(".")
        assert hasattr(getattr(bpy.ops, module), name) and getattr(getattr(bpy.ops, module), name).get_rna_type(), idname
        rna = getattr(getattr(bpy.ops, module), name).get_rna_type()
        log = self.log

        class Props:
            def __setattr__(self, key, value):
                assert key in rna.properties, (idname, key)
                log.append(f"{idname}.{key}")

        return Props()


@pytest.mark.compat
@pytest.mark.parametrize("running", [False, True])
def test_panels_draw_every_setting(running):
    from types import SimpleNamespace

    from bingrasp.addon import composition_panel as panels_compose

    panel = bpy.context.scene.bingrasp_compose
    bpy.ops.bingrasp.reset_config()
    panel.running = running
    log = []
    panels_compose.BINGRASP_PT_compose.draw(SimpleNamespace(layout=_Layout(log)), bpy.context)
    assert "out_dir" in log and ("progress" in log) == running
    for cls in panels_compose.SECTION_PANELS:
        assert cls.bl_parent_id == "BINGRASP_PT_compose" and cls.is_registered
        log = []
        cls.draw(SimpleNamespace(layout=_Layout(log), section=cls.section), bpy.context)
        specs = getattr(panel.config, cls.section).specs
        drawn = {name.split(".")[-1] if "config_item" not in name else None for name in log}
        assert {s.name for s in specs if s.prop != "COLLECTION"} <= drawn
