"""How each scene-config field appears as a Blender property, and its value conversions (no bpy).

:func:`section_specs` reads a section dataclass's field metadata (``kind``, ``lo``,
``hi``, ``options``, ``help`` from config_fields.py) and says which bpy property holds
it and with which arguments; config_properties.py turns that into PropertyGroups, so
a new config field shows up in the UI without code here. :func:`to_property` and
:func:`from_property` convert a config value to what the property stores and back
to the plain TOML value that goes through the config's own validation.

Blender's float properties are single precision: a float comes back as the shortest
decimal that rounds to the same float32 (0.003 stays 0.003), so any config value
with up to 7 significant digits survives the trip exactly. ``choices`` are stored as
an enum set and come back in the order of their options.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..common.config_fields import ConfigError

EMPTY_CHOICE = "__EMPTY__"
"""Enum identifier that stands for the empty string option (Blender enum ids must not be empty)."""

# config kind -> bpy property kind
SCALARS = {"number": "FLOAT", "integer": "INT", "flag": "BOOL", "text": "STRING", "choice": "ENUM"}
COLLECTIONS = {"vectors": "VECTOR", "strings": "STRING", "table_int_interval": "INT_TABLE"}


@dataclass(frozen=True)
class PropSpec:
    """One config field as a property: ``prop`` is FLOAT, INT, BOOL, STRING, ENUM, ENUM_FLAG,
    FLOAT_VECTOR, INT_VECTOR or COLLECTION (with ``item`` VECTOR, STRING or INT_TABLE)."""

    name: str
    kind: str
    prop: str
    section: str
    default: object
    args: dict = field(default_factory=dict)
    item: str | None = None
    item_args: dict = field(default_factory=dict)


def label(name: str) -> str:
    """``height_m`` -> ``Height (m)``, ``spot_angle_deg`` -> ``Spot Angle (deg)``."""
    units = {"m": "m", "deg": "deg", "k": "K", "w": "W", "px": "px", "kg_m3": "kg/m³", "m_s": "m/s", "rad_s": "rad/s", "to_m": "to m"}
    parts = name.split("_")
    for n in (2, 1):
        tail = "_".join(parts[-n:])
        if len(parts) > n and tail in units:
            return " ".join(p.capitalize() for p in parts[:-n]) + f" ({units[tail]})"
    return " ".join(p.capitalize() for p in parts)


def _default(f: dataclasses.Field):
    if f.default is not dataclasses.MISSING:
        return f.default
    return f.default_factory()


def _limits(meta: dict) -> dict:
    out = {}
    if meta.get("lo") is not None:
        out["min"] = meta["lo"]
    if meta.get("hi") is not None:
        out["max"] = meta["hi"]
    return out


def _option_label(option: str) -> str:
    if option == "":
        return "(none)"
    if option.isupper():
        return option if len(option) <= 4 else option.replace("_", " ").title()
    return label(option) if option.islower() else option


def _enum_items(options) -> list:
    return [(EMPTY_CHOICE if o == "" else o, _option_label(o), "") for o in options]


def _is_length(name: str) -> bool:
    return name.endswith("_m") and not name.endswith("_to_m")


def field_spec(f: dataclasses.Field, section: str = "") -> PropSpec:
    """The property spec of one dataclass field (raises ValueError for a field without a known kind)."""
    meta = dict(f.metadata)
    kind = meta.get("kind")
    if kind is None:
        raise ValueError(f"config field {f.name}: no 'kind' in its metadata; declare it with the helpers of config_fields.py")
    default = _default(f)
    args = {"name": label(f.name), "description": meta.get("help", "") or label(f.name)}
    if kind == "number":
        args.update(_limits(meta), default=float(default), precision=4 if _is_length(f.name) else 3)
        if _is_length(f.name):
            args["unit"] = "LENGTH"
        return PropSpec(f.name, kind, "FLOAT", section, default, args)
    if kind == "integer":
        return PropSpec(f.name, kind, "INT", section, default, dict(args, **_limits(meta), default=int(default)))
    if kind == "flag":
        return PropSpec(f.name, kind, "BOOL", section, default, dict(args, default=bool(default)))
    if kind == "text":
        extra = {"subtype": "FILE_PATH"} if f.name.endswith("_path") else {}
        return PropSpec(f.name, kind, "STRING", section, default, dict(args, default=str(default), **extra))
    if kind == "choice":
        return PropSpec(
            f.name,
            kind,
            "ENUM",
            section,
            default,
            dict(args, items=_enum_items(meta["options"]), default=EMPTY_CHOICE if default == "" else default),
        )
    if kind == "choices":
        return PropSpec(
            f.name,
            kind,
            "ENUM_FLAG",
            section,
            default,
            dict(args, items=_enum_items(meta["options"]), default=set(default), options={"ENUM_FLAG"}),
        )
    if kind in ("interval", "int_interval"):
        is_int = kind == "int_interval"
        args.update(_limits(meta), size=2, default=tuple(int(x) if is_int else float(x) for x in default))
        args["description"] = f"[low, high]: {args['description']}"
        if not is_int:
            args["precision"] = 4 if _is_length(f.name) else 3
            if _is_length(f.name):
                args["unit"] = "LENGTH"
        return PropSpec(f.name, kind, "INT_VECTOR" if is_int else "FLOAT_VECTOR", section, default, args)
    if kind == "vectors":
        item_args = dict(_limits(meta), size=meta["dim"], name=label(f.name), description=args["description"])
        if meta["dim"] in (3, 4) and "color" in f.name:
            item_args["subtype"] = "COLOR"
        else:
            item_args["precision"] = 4 if _is_length(f.name) else 3
            if _is_length(f.name):
                item_args["unit"] = "LENGTH"
        return PropSpec(f.name, kind, "COLLECTION", section, default, args, item="VECTOR", item_args=item_args)
    if kind == "strings":
        return PropSpec(f.name, kind, "COLLECTION", section, default, args, item="STRING", item_args={"name": label(f.name)})
    if kind == "table_int_interval":
        return PropSpec(f.name, kind, "COLLECTION", section, default, args, item="INT_TABLE", item_args={"min": 0})
    raise ValueError(f"config field {f.name}: kind {kind!r} has no property mapping; add it to config_prop_spec.field_spec")


def section_specs(cls, section: str = "") -> list[PropSpec]:
    """Property specs of every field of a section dataclass (TOML table ``[section]``), in field order."""
    return [field_spec(f, section) for f in dataclasses.fields(cls)]


def restore_float(x) -> float:
    """The float a single-precision property gave back, as the shortest decimal of that float32."""
    return float(np.format_float_positional(np.float32(x), unique=True, trim="0"))


def to_property(spec: PropSpec, value):
    """A config value as the property stores it (collections: a list of item values)."""
    if spec.prop == "ENUM":
        return EMPTY_CHOICE if value == "" else value
    if spec.prop == "ENUM_FLAG":
        return set(value)
    if spec.prop in ("FLOAT_VECTOR", "INT_VECTOR"):
        return tuple(value)
    if spec.item == "VECTOR":
        return [tuple(v) for v in value]
    if spec.item == "STRING":
        return list(value)
    if spec.item == "INT_TABLE":
        return [(str(k), tuple(v)) for k, v in value.items()]
    return value


def from_property(spec: PropSpec, raw):
    """A property's value as the plain TOML value of the config field (validated later by config_from_dict)."""
    if spec.prop == "FLOAT":
        return restore_float(raw)
    if spec.prop == "INT":
        return int(raw)
    if spec.prop == "BOOL":
        return bool(raw)
    if spec.prop == "STRING":
        return str(raw)
    if spec.prop == "ENUM":
        return "" if raw == EMPTY_CHOICE else str(raw)
    if spec.prop == "ENUM_FLAG":
        order = [item[0] for item in spec.args["items"]]
        return [o for o in order if o in set(raw)]
    if spec.prop == "FLOAT_VECTOR":
        return [restore_float(x) for x in raw]
    if spec.prop == "INT_VECTOR":
        return [int(x) for x in raw]
    if spec.item == "VECTOR":
        return [[restore_float(x) for x in v] for v in raw]
    if spec.item == "STRING":
        return [str(v) for v in raw]
    if spec.item == "INT_TABLE":
        table = {}
        for k, v in raw:
            key = str(k).strip()
            if not key:
                raise ConfigError(f"[{spec.section}] {spec.name}: a row has no name; fill it in or remove the row")
            if key in table:
                raise ConfigError(f"[{spec.section}] {spec.name}: {key!r} appears twice; keep one row per name")
            table[key] = [int(x) for x in v]
        return table
    raise AssertionError(spec.prop)
