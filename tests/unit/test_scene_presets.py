"""Scene presets (addon/scene_config.py SCENE_PRESETS, headless --scene-preset): under the TOML file and --set."""

import pytest

from bingrasp.common.config_fields import ConfigError
from bingrasp.headless.cli import build_parser
from bingrasp.scene.config import SCENE_PRESETS, load_config


def test_shallow_preset_gives_euro_containers_and_leaves_the_rest_default():
    config = load_config(scene_preset="shallow")
    assert config.carrier.footprints_m == ((0.4, 0.3), (0.6, 0.4))
    assert config.carrier.height_m == (0.10, 0.16)
    default = load_config()
    assert config.objects == default.objects and config.carrier.draft_deg == default.carrier.draft_deg
    assert default.carrier.height_m == (0.12, 0.32)


def test_file_and_overrides_win_key_by_key(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text("[carrier]\nheight_m = [0.2, 0.3]\n")
    config = load_config(path, ["carrier.draft_deg=[0.0, 1.0]"], "quick", "shallow")
    assert config.carrier.height_m == (0.2, 0.3)  # the file's key
    assert config.carrier.footprints_m == ((0.4, 0.3), (0.6, 0.4))  # the preset's other key stays
    assert config.carrier.draft_deg == (0.0, 1.0) and config.render.samples == 8
    assert SCENE_PRESETS["shallow"]["carrier"]["height_m"] == [0.10, 0.16]  # the preset table is not changed by loading


def test_unknown_preset_is_named():
    with pytest.raises(ConfigError, match="shallow"):
        load_config(scene_preset="deep")
    assert build_parser().parse_args(["--out", "x", "--scene-preset", "shallow"]).scene_preset == ["shallow"]
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--out", "x", "--scene-preset", "deep"])


def test_presets_apply_in_order_a_later_one_winning_key_by_key():
    both = load_config(scene_preset=("shallow", "topdown"))
    assert both.carrier.footprints_m == ((0.4, 0.3), (0.6, 0.4)) and both.carrier.height_m == (0.10, 0.16)  # shallow's
    assert both.camera.height_m == (0.75, 1.1) and both.camera.tilt_deg == (0.0, 6.0)  # topdown's, over shallow's camera
    assert not both.table.enabled and both.distractors.inside_count == (0, 0)
    reverse = load_config(scene_preset=("topdown", "shallow"))
    assert reverse.camera.height_m == (0.55, 1.2) and reverse.camera.tilt_deg == both.camera.tilt_deg
    args = build_parser().parse_args(["--out", "x", "--scene-preset", "shallow", "--scene-preset", "topdown"])
    assert args.scene_preset == ["shallow", "topdown"]


def test_no_preset_named_gives_the_defaults():
    assert load_config(scene_preset="") == load_config(scene_preset=None) == load_config(scene_preset=()) == load_config()


def test_a_preset_named_twice_is_refused():
    with pytest.raises(ConfigError, match="named twice"):
        load_config(scene_preset=["shallow", "shallow"])
    with pytest.raises(ConfigError, match="deep"):
        load_config(scene_preset=["shallow", "deep"])
