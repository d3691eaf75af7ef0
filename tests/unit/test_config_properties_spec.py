"""The pure half of the Composition panel's properties: field specs and value conversions (no bpy)."""

import dataclasses
from dataclasses import dataclass

import numpy as np
import pytest

from bingrasp.common import config_fields as cf
from bingrasp.scene.config import SECTIONS, SceneConfig, config_from_dict, load_config
from bingrasp.scene.config_prop_spec import EMPTY_CHOICE, field_spec, from_property, label, restore_float, section_specs, to_property


def _as_blender_stores(spec, value):
    """What a bpy property gives back for ``value``: floats are single precision, enum sets are unordered."""
    if spec.prop in ("FLOAT",):
        return float(np.float32(value))
    if spec.prop == "FLOAT_VECTOR":
        return tuple(float(np.float32(x)) for x in value)
    if spec.item == "VECTOR":
        return [tuple(float(np.float32(x)) for x in v) for v in value]
    if spec.prop == "ENUM_FLAG":
        return set(sorted(value, reverse=True))
    return value


def _through_properties(config: SceneConfig) -> SceneConfig:
    tables = {}
    for section, cls in SECTIONS.items():
        values = getattr(config, section)
        tables[section] = {
            s.name: from_property(s, _as_blender_stores(s, to_property(s, getattr(values, s.name)))) for s in section_specs(cls, section)
        }
    return config_from_dict(tables, "test")


def test_every_config_field_has_a_property():
    for section, cls in SECTIONS.items():
        specs = section_specs(cls, section)
        assert [s.name for s in specs] == [f.name for f in dataclasses.fields(cls)]
        assert all(s.section == section for s in specs)
    kinds = {s.name: s.prop for s in section_specs(SECTIONS["carrier"], "carrier")}
    assert kinds["height_m"] == "FLOAT_VECTOR" and kinds["source"] == "ENUM" and kinds["colors"] == "COLLECTION"
    height = next(s for s in section_specs(SECTIONS["carrier"], "carrier") if s.name == "height_m")
    assert (height.args["min"], height.args["max"], height.args["size"], height.args["unit"]) == (0.03, 2.0, 2, "LENGTH")
    colors = next(s for s in section_specs(SECTIONS["carrier"], "carrier") if s.name == "colors")
    assert colors.item == "VECTOR" and colors.item_args["subtype"] == "COLOR" and colors.item_args["size"] == 3


def test_a_new_field_of_any_kind_gets_a_property_by_itself():
    @dataclass(frozen=True)
    class NewSection:
        a: tuple = cf.interval((0.1, 0.2), lo=0.0, help="an interval")
        b: tuple = cf.int_interval((1, 2))
        c: float = cf.number(0.5, hi=1.0)
        d: int = cf.integer(3)
        e: bool = cf.flag(True)
        f_path: str = cf.text("")
        g: str = cf.choice("", ("", "x"))
        h: tuple = cf.choices(("p",), ("p", "q"))
        i: tuple = cf.vectors(((1.0, 2.0),), 2)
        j: tuple = cf.strings(("s",))
        k: dict = cf.table_of_int_intervals()

    specs = {s.name: s for s in section_specs(NewSection, "new")}
    assert {n: (s.prop, s.item) for n, s in specs.items()} == {
        "a": ("FLOAT_VECTOR", None),
        "b": ("INT_VECTOR", None),
        "c": ("FLOAT", None),
        "d": ("INT", None),
        "e": ("BOOL", None),
        "f_path": ("STRING", None),
        "g": ("ENUM", None),
        "h": ("ENUM_FLAG", None),
        "i": ("COLLECTION", "VECTOR"),
        "j": ("COLLECTION", "STRING"),
        "k": ("COLLECTION", "INT_TABLE"),
    }
    assert specs["a"].args["description"] == "[low, high]: an interval"
    assert specs["f_path"].args["subtype"] == "FILE_PATH"
    assert specs["g"].args["default"] == EMPTY_CHOICE and specs["g"].args["items"][0][1] == "(none)"
    assert specs["h"].args["options"] == {"ENUM_FLAG"} and specs["h"].args["default"] == {"p"}


def test_a_field_without_metadata_is_refused_with_a_clear_error():
    @dataclass(frozen=True)
    class Bad:
        plain: float = 1.0

    with pytest.raises(ValueError, match="plain: no 'kind' in its metadata"):
        field_spec(dataclasses.fields(Bad)[0])


@pytest.mark.parametrize(
    "overrides",
    [
        [],
        [
            "carrier.height_m=[0.1234567, 0.2]",
            "objects.counts={cube=[1, 4]}",
            "objects.object_ids=['cube']",
            "lights.types=['SPOT', 'AREA']",
            "render.preset=''",
            "physics.settle_speed_m_s=1e-5",
            "carrier.colors=[[0.1, 0.2, 0.3], [0.9, 0.8, 0.7]]",
            "packaging.kinds=['crumpled']",
        ],
    ],
)
def test_config_survives_single_precision_properties(overrides):
    config = load_config(None, overrides)
    back = _through_properties(config)
    if "lights.types=['SPOT', 'AREA']" in overrides:  # enum sets come back in option order
        assert back.lights.types == ("AREA", "SPOT")
        back = dataclasses.replace(back, lights=dataclasses.replace(back.lights, types=config.lights.types))
    assert back == config


def test_restore_float_gives_the_shortest_decimal_of_the_float32():
    for x in (0.003, 0.1, 1e-6, 0.0425, 612.5, 30000.0, 0.1234567):
        stored = float(np.float32(x))
        assert stored != x or x in (612.5, 30000.0)
        assert restore_float(stored) == x
    assert restore_float(float(np.float32(0.123456789))) == pytest.approx(0.12345679, abs=0)


def test_labels_name_the_unit():
    assert label("height_m") == "Height (m)"
    assert label("density_kg_m3") == "Density (kg/m³)"
    assert label("settle_speed_m_s") == "Settle Speed (m/s)"
    assert label("spot_angle_deg") == "Spot Angle (deg)"
    assert label("samples") == "Samples"


def test_table_rows_must_be_named_once():
    spec = next(s for s in section_specs(SECTIONS["objects"], "objects") if s.name == "counts")
    assert from_property(spec, [("a", (1, 2)), ("b", (0, 1))]) == {"a": [1, 2], "b": [0, 1]}
    with pytest.raises(cf.ConfigError, match=r"\[objects\] counts: 'a' appears twice"):
        from_property(spec, [("a", (1, 2)), ("a", (0, 1))])
    with pytest.raises(cf.ConfigError, match="a row has no name"):
        from_property(spec, [(" ", (1, 2))])
