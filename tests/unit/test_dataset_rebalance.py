"""Imbalance figures (dataset/balance.py), the rebalance config (dataset/rebalance.py), merging, and the closed loop:
a biased synthetic dataset -> report -> rebalance.toml -> extra scenes with it -> merge -> report: the figures go down."""

import dataclasses
import json
import math
from collections import Counter

import numpy as np
import pytest

from bingrasp.common.config_fields import ConfigError
from bingrasp.common.dataset_layout import DatasetError
from bingrasp.dataset.balance import BalanceConfig, Histogram, counter_histogram, figures, int_bins, interval_histogram
from bingrasp.dataset.cli import main
from bingrasp.dataset.config import StatsConfig
from bingrasp.dataset.merge import merge_datasets
from bingrasp.dataset.reader import Dataset
from bingrasp.dataset.rebalance import (
    object_suggestions,
    rebalance_toml,
    scenes_to_even,
    suggestions,
    under_run,
    write_rebalance,
)
from bingrasp.dataset.stats import write_report
from bingrasp.scene.config import config_from_dict, load_config
from bingrasp.scene.synthetic import SyntheticConfig, make_dataset

BIASED = """
[objects]
counts = {box_small = [3, 5], box_long = [0, 1], box_flat = [0, 0]}
total_count = [1, 8]
[camera]
tilt_deg = [0.0, 3.0]
height_m = [0.6, 0.7]
[lights]
count = [1, 1]
types = ["AREA"]
power_w = [50.0, 60.0]
[packaging]
flips_count = [0, 2]
crumpled_count = [0, 0]
[carrier]
footprints_m = [[0.32, 0.22]]
colors = [[0.05, 0.18, 0.55]]
"""
SMALL = SyntheticConfig(scenes=10, width=96, height=72, seed=5)


def _hist(counts, bins=(), integer=False, name="q", key="[camera] tilt_deg", labels=None):
    labels = labels or tuple(str(k) for k in range(len(counts)))
    return Histogram(name, key, labels, tuple(counts), tuple(bins), integer)


def test_figures_of_known_counts():
    even = _hist((4, 4, 4))
    assert even.ratio == 1.0 and even.distance == 0.0 and even.under(0.8) == []
    skewed = _hist((6, 2, 0))
    assert math.isinf(skewed.ratio) and skewed.distance == pytest.approx(0.5 * (abs(0.75 - 1 / 3) + abs(0.25 - 1 / 3) + 1 / 3))
    assert skewed.under(0.8) == [1, 2]  # even count 8/3: 2 < 2.13
    row = skewed.row()
    assert row["ratio"] is None and row["empty_bins"] == 1 and row["counts"] == {"0": 6, "1": 2, "2": 0}
    assert int_bins(0, 33, 6) == ((0, 5), (6, 11), (12, 17), (18, 23), (24, 29), (30, 33))
    h = interval_histogram("tilt", "[camera] tilt_deg", [0.5, 2.0, 5.0, 29.0], [(0.0, 30.0)], 6)
    assert h.counts == (3, 0, 0, 0, 0, 1) and h.bins[1] == (5.0, 10.0)  # an edge value goes to the lower bin
    lights = interval_histogram("lights", "[lights] count", [1, 1, 2, 3, 3, 3], [(1, 3)], 6, integer=True)
    assert lights.counts == (2, 1, 3) and lights.labels == ("1", "2", "3")
    objects = counter_histogram("objects", "[objects] counts", Counter({"a": 5}), {"a", "b"})
    assert objects.labels == ("a", "b") and objects.counts == (5, 0)


def test_under_run_takes_the_run_with_the_largest_shortfall():
    assert under_run(_hist((12, 0, 0, 0, 0, 0)), 0.8) == (1, 5)
    assert under_run(_hist((0, 5, 5, 0, 0, 0)), 0.8) == (3, 5)  # [0] lacks 1.67, [3..5] lack 5
    assert under_run(_hist((3, 3, 3)), 0.8) is None
    # 12 scenes, 6 bins, run of 5 empty bins: 2 / (1/5 - 1/6) = 60 extra scenes bring each to 72 / 6
    assert scenes_to_even(_hist((12, 0, 0, 0, 0, 0)), (1, 5)) == 60


def test_object_counts_share_the_mean_out_by_shortfall():
    h = counter_histogram("objects", "[objects] counts", Counter({"a": 30, "b": 10}), {"a", "b", "c"})
    sugs = {s.key: s.value for s in object_suggestions(h, 4.0, BalanceConfig())}
    # shortfalls b 20, c 30 of 50: highs round(2 * 4 * 20 / 50) = 3 and round(2 * 4 * 30 / 50) = 5
    assert sugs == {"object_ids": ["b", "c"], "counts": {"b": [0, 3], "c": [0, 5]}, "total_count": [1, 8]}
    even = counter_histogram("objects", "[objects] counts", Counter({"a": 10, "b": 9}), {"a", "b"})
    assert object_suggestions(even, 4.0, BalanceConfig()) == []


def _stats(**over):
    s = {
        "n_scenes": 12,
        "instances_per_object": Counter({"a": 30, "b": 10}),
        "reachable_per_object": Counter({"a": 60, "b": 5}),
        "object_shapes": {"a": "box", "b": "box", "c": "box"},
        "objects_per_scene": np.full(12, 4.0),
        "camera_tilt_deg": np.full(12, 1.0),
        "camera_height_m": np.linspace(0.5, 1.5, 12),
        "light_power_w": np.full(12, 20.0),
        "lights_per_scene": np.ones(12),
        "light_types": Counter({"AREA": 12}),
        "carrier_outer_m": np.tile([0.3, 0.2], (12, 1)),
        "carrier_colors": np.tile([0.05, 0.18, 0.55], (12, 1)),
        "packaging_per_scene": np.zeros(12),
        "fill_volume_fraction": np.full(12, 0.02),
    }
    return {**s, **over}


def test_suggestions_of_known_statistics_load_as_a_scene_config(tmp_path):
    s = _stats()
    sugs = suggestions(s, figures(s), None)
    got = {(x.section, x.key): x.value for x in sugs}
    assert got[("camera", "tilt_deg")] == [5.0, 30.0]
    assert got[("camera", "height_m")] == [0.5, 1.5]  # even already: the whole range
    assert got[("lights", "count")] == [2, 3] and got[("lights", "types")] == ["POINT", "SPOT"]
    assert got[("lights", "power_w")][0] == pytest.approx(25.8, abs=0.1) and got[("lights", "power_w")][1] == 80.0
    assert got[("carrier", "footprints_m")] == [[0.4, 0.3], [0.6, 0.4]]
    assert got[("packaging", "flips_count")] == [6, 30]  # 6-33 pieces, less up to 3 crumpled
    assert got[("objects", "fill_fraction")] == [0.083, 0.5]
    assert got[("objects", "object_ids")] == ["b", "c"]
    assert all(x.note for x in sugs)
    text = rebalance_toml(sugs, None, "test")
    lines, section = text.splitlines(), None
    for k, line in enumerate(lines):  # the comment line right above each suggested key names its figure
        section = line[1:-1] if line.startswith("[") else section
        if " = " in line and (section, line.split(" = ")[0]) in got:
            assert lines[k - 1].startswith("# ")
    path = tmp_path / "r.toml"
    path.write_text(text)
    cfg = load_config(path)
    assert cfg.camera.tilt_deg == (5.0, 30.0) and cfg.objects.counts == {"b": (0, 3), "c": (0, 5)}


def test_only_known_keys_and_valid_values_pass():
    with pytest.raises(ConfigError, match="unknown key"):
        config_from_dict({"camera": {"tilt": [0, 5]}})
    with pytest.raises(ConfigError, match="balance.bins|\\[balance\\] bins"):
        BalanceConfig(bins=1)


def test_an_edited_rebalance_file_is_kept(tmp_path):
    first, note = write_rebalance(tmp_path, "[camera]\ntilt_deg = [5.0, 30.0]\n")
    assert first.name == "rebalance.toml" and note is None
    again, note = write_rebalance(tmp_path, "[camera]\ntilt_deg = [10.0, 30.0]\n")
    assert again == first and note is None  # the report's own, unedited: rewritten
    first.write_text(first.read_text() + "# mine\n")
    kept = first.read_text()
    other, note = write_rebalance(tmp_path, "[camera]\ntilt_deg = [0.0, 30.0]\n")
    assert other.name == "rebalance-2.toml" and "kept it" in note and first.read_text() == kept


def test_merge_refuses_clashing_scenes(tmp_path):
    a = make_dataset(tmp_path / "a", dataclasses.replace(SMALL, scenes=1))
    b = make_dataset(tmp_path / "b", dataclasses.replace(SMALL, scenes=1, camera_tilt_deg=(5.0, 6.0)))
    with pytest.raises(DatasetError, match="--start 1"):
        merge_datasets(b, a)
    with pytest.raises(DatasetError, match="into itself"):
        merge_datasets(a, a)
    c = make_dataset(tmp_path / "c", dataclasses.replace(SMALL, scenes=1, start=1))
    assert merge_datasets(c, a) == {"copied": 1, "skipped": 0, "scene_count": 2}
    assert merge_datasets(c, a)["skipped"] == 1  # a rerun copies nothing
    assert json.loads((a / "dataset.json").read_text())["merged"][0]["scenes"] == 1


def test_the_loop_lowers_the_imbalance_figures(tmp_path, capsys):
    """Biased dataset -> report -> rebalance.toml -> as many extra scenes with it -> merge -> report: every figure the
    rebalance config steers is closer to even (the distance from even drops)."""
    biased = tmp_path / "biased.toml"
    biased.write_text(BIASED)
    root = make_dataset(tmp_path / "ds", SMALL, scene=load_config(biased))
    assert main(["stats", str(root)]) == 0
    out = capsys.readouterr().out
    assert "rebalance config:" in out and "imbalance: camera tilt (deg): distance from even 0.833" in out
    before = json.loads((root / "report" / "stats.json").read_text())
    path = root / "report" / "rebalance.toml"
    assert before["rebalance"]["path"] == str(path) and "rebalance.toml" in (root / "report" / "report.md").read_text()
    extra = make_dataset(tmp_path / "extra", dataclasses.replace(SMALL, start=SMALL.scenes), scene=load_config(path))
    assert merge_datasets(extra, root)["copied"] == SMALL.scenes
    after = write_report(Dataset(root), root / "report", StatsConfig())
    steered = {s["section"] for s in before["rebalance"]["suggestions"]}
    assert steered == {"objects", "camera", "lights", "carrier", "packaging"}
    figures_before = {r["name"]: r for r in before["imbalance"]}
    for row in after["imbalance"]:
        old = figures_before[row["name"]]
        assert row["bins"] == old["bins"]  # the same bins: comparable
        if row["key"]:
            assert row["distance"] < old["distance"], (row["name"], old["distance"], row["distance"])
    print("loop:", {r["name"]: (figures_before[r["name"]]["distance"], r["distance"]) for r in after["imbalance"]})
