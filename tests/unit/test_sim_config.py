"""Config sections from presets, TOML and overrides, with clear errors."""

import pytest

pytest.importorskip("trimesh")

from bingrasp.sim.config import ConfigError, build_config, preset_objects


def test_presets_and_overrides(tmp_path):
    cfg = build_config("quick")
    assert cfg.trials.min_trials >= 10
    assert set(preset_objects("quick")) >= {"cube", "pyramid", "ring", "cylinder", "box", "sphere"}
    toml = tmp_path / "sim.toml"
    toml.write_text("[trials]\nmax_trials = 30\nlateral_friction = [0.2, 0.8]\n[gripper]\nstroke_m = 0.1\n")
    cfg = build_config("full", toml, {"physics": {"hz": 120}})
    assert cfg.trials.max_trials == 30 and cfg.trials.lateral_friction == (0.2, 0.8)
    assert cfg.gripper.stroke_m == 0.1 and cfg.gripper.name == "franka_panda_hand"
    assert cfg.physics.hz == 120.0


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"trials": {"max_trial": 3}}, "[trials] max_trial: unknown key; did you mean 'max_trials'?"),
        ({"trials": {"min_trials": 5}}, "at least 10"),
        ({"trials": {"lateral_friction": [0.9, 0.1]}}, "lateral_friction"),
        ({"physics": {"hz": "fast"}}, "[physics] hz"),
        ({"physics": {"hz": 20}}, "below 30 Hz"),
        ({"physics": {"shake_rate_hz": 0}}, "[physics] shake_rate_hz"),
        ({"nosuch": {"a": 1}}, "unknown section [nosuch]"),
        ({"gripper": {"stroke": 1}}, "unknown key(s) stroke"),
    ],
)
def test_bad_values_name_the_key(overrides, message):
    with pytest.raises(ConfigError) as err:
        build_config("full", None, overrides)
    assert message in str(err.value)


def test_bad_toml_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[trials\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        build_config("full", bad)
    with pytest.raises(ConfigError, match="not found"):
        build_config("full", tmp_path / "missing.toml")
