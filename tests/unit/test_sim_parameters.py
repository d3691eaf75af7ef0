"""Trial parameter sampling: intervals from the object and the gripper, log-uniform mass and force."""

import dataclasses

import numpy as np
import pytest

from bingrasp.sim.config import ConfigError, build_config
from bingrasp.sim.gripper import PANDA
from bingrasp.sim.parameters import derive_intervals, draw, sample_params


def test_log_uniform_draws_spread_evenly_in_log_space():
    rng = np.random.default_rng(0)
    values = np.array([draw(rng, (1.0, 100.0), "log-uniform") for _ in range(4000)])
    assert values.min() >= 1.0 and values.max() <= 100.0
    assert np.median(values) == pytest.approx(10.0, rel=0.1)  # the geometric mean, not 50.5
    assert np.mean(values < 10.0) == pytest.approx(0.5, abs=0.03)
    uniform = np.array([draw(rng, (1.0, 100.0), "uniform") for _ in range(4000)])
    assert np.median(uniform) == pytest.approx(50.5, rel=0.1)


def test_intervals_follow_the_object_and_the_gripper():
    cfg = build_config("full").trials
    iv = derive_intervals(1e-4, PANDA, cfg)  # 100 cm^3
    assert iv.mass_kg == pytest.approx((1e-4 * cfg.density_kg_m3[0], 1e-4 * cfg.density_kg_m3[1]))
    assert iv.force_n[1] == pytest.approx(PANDA.force_continuous_n)
    assert iv.to_dict()["force_distribution"] == "log-uniform"
    draws = sample_params(iv, np.random.default_rng(1), 2000)
    forces = np.array([p.force_n for p in draws])
    assert np.mean(forces < 10.0) > 0.4  # most of the decisive low-force range is sampled
    flat = dataclasses.replace(iv, force_distribution="uniform")
    forces_flat = np.array([p.force_n for p in sample_params(flat, np.random.default_rng(1), 2000)])
    assert np.mean(forces_flat < 10.0) < 0.15


def test_unknown_distribution_is_refused_with_the_choices():
    with pytest.raises(ConfigError, match="force_distribution.*log-uniform.*uniform"):
        build_config("full", overrides={"trials": {"force_distribution": "gaussian"}})
