"""Scene config: defaults, validation errors, presets, overrides, TOML round trip, sensor presets."""

import pytest

from bingrasp.common.config_fields import ConfigError
from bingrasp.scene import sensors
from bingrasp.scene.config import config_from_dict, config_to_toml, load_config


def test_defaults_are_valid_and_cover_the_common_carriers():
    cfg = load_config()
    assert (0.6, 0.4) in cfg.carrier.footprints_m and (0.3, 0.2) in cfg.carrier.footprints_m
    assert cfg.carrier.height_m == (0.12, 0.32)  # KLT heights 120-320 mm
    assert set(cfg.packaging.kinds) == {"flips", "crumpled"}
    assert cfg.render.engine == "CYCLES" and cfg.render.samples == 32


@pytest.mark.parametrize(
    "tables, needle",
    [
        ({"carrier": {"hieght_m": [0.1, 0.2]}}, "did you mean 'height_m'"),
        ({"carrier": {"height_m": [0.3, 0.2]}}, "low 0.3 is above high 0.2"),
        ({"lights": {"types": ["LASER"]}}, "'LASER' is not one of"),
        ({"objects": {"count_per_object": [1.5, 2]}}, "whole numbers"),
        ({"camera": {"clip_start_m": 1.0, "clip_end_m": 0.5}}, "clip_end_m"),
        ({"render": {"samples": 0}}, "below the minimum 1"),
        ({"scene": {}}, "unknown section [scene]"),
        ({"carrier": {"source": "mesh"}}, "mesh_path"),
        ({"camera": {"sensor_depth": ["kinect_v2"]}}, "unknown sensor model(s) kinect_v2"),
        ({"camera": {"sensor_depth": ["kinect_v1", "kinect_v1"]}}, "named twice"),
    ],
)
def test_bad_values_name_section_key_and_fix(tables, needle):
    with pytest.raises(ConfigError) as err:
        config_from_dict(tables, "my.toml")
    assert needle in str(err.value) and "my.toml" in str(err.value)


def test_single_number_is_a_fixed_interval_and_case_is_forgiven():
    cfg = config_from_dict({"carrier": {"height_m": 0.2}, "render": {"engine": "eevee"}})
    assert cfg.carrier.height_m == (0.2, 0.2) and cfg.render.engine == "EEVEE"


def test_preset_fills_unset_keys_and_explicit_keys_win(tmp_path):
    quick = load_config(preset="quick")
    assert (quick.render.samples, quick.render.denoise_quality) == (8, "FAST")
    path = tmp_path / "c.toml"
    path.write_text('[render]\npreset = "quick"\nsamples = 16\n')
    cfg = load_config(path)
    assert cfg.render.samples == 16 and cfg.render.denoise_prefilter == "FAST"


def test_overrides_parse_toml_values_and_bare_words():
    cfg = load_config(None, ["render.samples=4", "camera.intrinsics=realsense_d435", "objects.counts={cube = [2, 3]}"])
    assert cfg.render.samples == 4 and cfg.camera.intrinsics == "realsense_d435" and cfg.objects.counts == {"cube": (2, 3)}
    with pytest.raises(ConfigError, match="section.key=value"):
        load_config(None, ["samples=4"])


def test_written_config_reads_back_identical(tmp_path):
    cfg = load_config(None, ["render.preset='eevee'", "lights.count=[2, 5]", "objects.object_ids=['a', 'b']"])
    path = tmp_path / "config.toml"
    path.write_text(config_to_toml(cfg))
    assert load_config(path) == cfg


def test_missing_and_broken_files_are_named(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[carrier\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(bad)


def test_sensor_presets_give_their_depth_resolutions():
    l515 = sensors.preset_intrinsics("realsense_l515")
    d435 = sensors.preset_intrinsics("realsense_d435")
    assert (l515.width, l515.height) == (640, 480) and (d435.width, d435.height) == (848, 480)
    # 87 deg horizontal FOV of the D435 depth camera: fx = 424 / tan(43.5 deg)
    assert d435.fx == pytest.approx(424 / 0.94896, rel=1e-4) and d435.fx == d435.fy
    half = l515.scaled(0.5)
    assert (half.width, half.height, half.fx, half.cx) == (320, 240, pytest.approx(l515.fx / 2), 160.0)
    cfg = load_config(
        None,
        [
            "camera.intrinsics='custom'",
            "camera.fx=500.0",
            "camera.fy=500.0",
            "camera.cx=100.0",
            "camera.cy=90.0",
            "camera.width=200",
            "camera.height=180",
        ],
    )
    assert cfg.camera.render_intrinsics().K[0, 2] == 100.0
