"""The one config machinery (common/config_fields.py, common/config_layers.py) as sim, model and dataset use it."""

import argparse
import dataclasses

import pytest

from bingrasp.common.config_fields import ConfigError
from bingrasp.common.config_layers import add_section_arguments, given_arguments, merge_layers, set_tables


def test_a_section_checks_its_fields_when_code_makes_it():
    from bingrasp.sim.config import TrialPhysicsConfig, TrialsConfig

    assert TrialPhysicsConfig(hz="120").hz == 120.0 and isinstance(TrialPhysicsConfig(solver_iterations=7.0).solver_iterations, int)
    with pytest.raises(ConfigError, match=r"\[trials\] lateral_friction: low 0.9 is above high 0.1"):
        TrialsConfig(lateral_friction=(0.9, 0.1))
    with pytest.raises(ConfigError, match="below 30 Hz"):  # validate() runs too
        TrialPhysicsConfig(hz=20.0)
    base = TrialsConfig()
    with pytest.raises(ConfigError, match=r"\[trials\] max_trials = 5: must be >= min_trials"):
        dataclasses.replace(base, max_trials=5)


def test_number_lists_and_optional_intervals():
    from bingrasp.sim.config import CandidatesConfig, TrialsConfig

    assert TrialsConfig(mass_kg=[]).mass_kg == () and TrialsConfig(mass_kg=[0.1, 2]).mass_kg == (0.1, 2.0)
    assert CandidatesConfig(depth_offsets_m=[0, 0.01]).depth_offsets_m == (0.0, 0.01)
    with pytest.raises(ConfigError, match="at least 1 number"):
        CandidatesConfig(depth_offsets_m=[])
    with pytest.raises(ConfigError, match=r"\[trials\] thresholds: 1.5 is above the maximum 1.0"):
        TrialsConfig(thresholds=(0.5, 1.5))


def test_layers_name_where_a_bad_value_comes_from(tmp_path):
    from bingrasp.sim.config import SECTIONS, build_config

    toml = tmp_path / "sim.toml"
    toml.write_text("[physics]\nhz = 'fast'\n")
    with pytest.raises(ConfigError, match=rf"{toml}: \[physics\] hz: expected a number"):
        build_config("full", toml)
    with pytest.raises(ConfigError, match=r"command line: \[candidates\] n_roll: 0 is below the minimum 1"):
        build_config("full", None, {"candidates": {"n_roll": 0}})
    # later layers win key by key; strings as typed on a command line are read as TOML values
    toml.write_text("[trials]\nmax_trials = 30\nlateral_friction = [0.2, 0.8]\n")
    merged = merge_layers(SECTIONS, [("file", {"trials": {"max_trials": 30, "batch": 4}}), ("cli", set_tables(["trials.batch=6"]))])
    assert merged["trials"] == {"max_trials": 30, "batch": 6}
    cfg = build_config("quick", toml, set_tables(["trials.lateral_friction=0.3,0.7", "physics.sat_contacts=no"]))
    assert cfg.trials.max_trials == 30 and cfg.trials.lateral_friction == (0.3, 0.7) and cfg.physics.sat_contacts is False
    assert cfg.candidates.n_azimuth == 8  # the preset's value, untouched by the later layers
    with pytest.raises(ConfigError, match="write section.key=value"):
        set_tables(["trials"])


def test_command_line_flags_come_from_the_section_declaration():
    from bingrasp.model.config import TrainConfig, load_config

    parser = argparse.ArgumentParser()
    add_section_arguments(parser, TrainConfig)
    args = parser.parse_args(["--lr", "3e-3", "--objects", "a, b", "--no-reachable-only", "--network", "ggcnn2"])
    given = given_arguments(args, TrainConfig)
    assert given == {"lr": "3e-3", "objects": "a, b", "reachable_only": False, "network": "ggcnn2"}
    cfg = load_config("quick", None, given)
    assert cfg.lr == 0.003 and cfg.objects == ("a", "b") and cfg.reachable_only is False and cfg.epochs == 6
    with pytest.raises(ConfigError, match=r"command line: \[train\] lr: -1.0 must be above 0"):
        load_config("default", None, {"lr": "-1"})
    assert "one of ggcnn, ggcnn2" in parser.format_help().replace("\n", " ").replace("  ", " ")


def test_a_saved_training_config_is_read_tolerantly_but_checked(tmp_path):
    from bingrasp.model.config import TrainConfig

    saved = dict(TrainConfig(positives="top_down").to_dict(), retired_option=3)
    del saved["graded_factor"]  # written before the option existed
    cfg = TrainConfig.from_saved(saved, "m/model.json")
    assert cfg.positives == "top_down" and cfg.graded_factor == TrainConfig().graded_factor
    with pytest.raises(ConfigError, match=r"m/model.json: \[train\] positives: 'nearest' is not one of .*retrain"):
        TrainConfig.from_saved(dict(saved, positives="nearest"), "m/model.json")
