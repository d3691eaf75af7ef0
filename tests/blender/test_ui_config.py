"""The Composition panel's config properties (bpy background mode).

Known answers: the properties hold a config exactly (and back); a fresh scene holds the
default config and hand edits survive; list entries come and go by operators; bad values
and a bad library folder are reports, not exceptions; Save Config writes what Load Config
and load_config read; the panels draw every setting.
"""

import tomllib

import bpy
import pytest

from bingrasp.addon.config_properties import config_from_properties, config_to_properties
from bingrasp.scene.config import SceneConfig, load_config

from .composition_helpers import NON_DEFAULT, panel_with, snapshot
from .fixtures import FAST, write_cube_library

pytestmark = pytest.mark.usefixtures("registered_addon")


@pytest.fixture(scope="module")
def cube_library(tmp_path_factory):
    return write_cube_library(tmp_path_factory.mktemp("lib"))


# ------------------------------------------------------------------ properties <-> config
@pytest.mark.compat
@pytest.mark.parametrize("overrides", [[], NON_DEFAULT], ids=["defaults", "non_default"])
def test_properties_and_config_round_trip(overrides):
    config = load_config(None, overrides)
    props = bpy.context.scene.bingrasp_compose.config
    config_to_properties(config, props)
    assert config_from_properties(props) == config  # config -> properties -> config
    before = snapshot(props)
    other = bpy.data.scenes.new("other").bingrasp_compose.config
    config_to_properties(config_from_properties(props), other)
    assert snapshot(other) == before  # properties -> config -> properties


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
    snap = snapshot(props)
    config_to_properties(config, props)
    assert snapshot(props) == snap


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
    panel = panel_with(cube_library, FAST)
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
    panel = panel_with(None, FAST)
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


@pytest.mark.compat
def test_save_config_round_trips_through_load_config(tmp_path, cube_library):
    panel = panel_with(cube_library, NON_DEFAULT)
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
    assert snapshot(other.bingrasp_compose.config) == snapshot(panel.config)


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
