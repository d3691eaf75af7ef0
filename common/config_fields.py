"""Typed config fields for dataclass sections, read from TOML tables, and a TOML writer (no bpy).

The one config machinery of bingrasp (scene, simulation, training and dataset commands). A
section is a dataclass whose fields are declared with the helpers here (:func:`interval`,
:func:`number`, :func:`choice`, ...). :func:`build_section` turns a TOML table into the
dataclass, checks every key and value, and raises :class:`ConfigError` naming the section,
the key and what is allowed. A section that derives from :class:`Section` is checked the same
way when code makes it directly. Layers (preset, TOML file, ``--set``, command-line flags)
are in :mod:`.config_layers`.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
from dataclasses import field
from typing import ClassVar


class ConfigError(ValueError):
    """A config key or value is wrong; the message names ``[section] key`` and the fix."""


def _meta(kind, help_text, **extra):
    return {"kind": kind, "help": help_text, **extra}


def interval(default, lo=None, hi=None, gt=None, help=""):
    """A float interval ``[low, high]`` (a single number means a fixed value), both ends in ``[lo, hi]`` (above ``gt``)."""
    return field(default=tuple(float(x) for x in default), metadata=_meta("interval", help, lo=lo, hi=hi, gt=gt))


def int_interval(default, lo=None, hi=None, help=""):
    """An integer interval ``[low, high]``, both ends included."""
    return field(default=tuple(int(x) for x in default), metadata=_meta("int_interval", help, lo=lo, hi=hi))


def number(default, lo=None, hi=None, gt=None, help=""):
    """A float in ``[lo, hi]`` (``gt``: strictly above it)."""
    return field(default=float(default), metadata=_meta("number", help, lo=lo, hi=hi, gt=gt))


def integer(default, lo=None, hi=None, help=""):
    return field(default=int(default), metadata=_meta("integer", help, lo=lo, hi=hi))


def flag(default, help=""):
    return field(default=bool(default), metadata=_meta("flag", help))


def text(default="", help=""):
    return field(default=str(default), metadata=_meta("text", help))


def choice(default, options, help=""):
    """One string out of ``options``."""
    return field(default=default, metadata=_meta("choice", help, options=tuple(options)))


def choices(default, options, help=""):
    """A non-empty list of strings out of ``options`` (the sampler picks among them)."""
    return field(default=tuple(default), metadata=_meta("choices", help, options=tuple(options)))


def numbers(default, lo=None, hi=None, min_len=0, help=""):
    """A list of numbers (any length from ``min_len``), each within ``[lo, hi]``."""
    return field(default=tuple(float(x) for x in default), metadata=_meta("numbers", help, lo=lo, hi=hi, min_len=min_len))


def optional_interval(default=(), lo=None, hi=None, help=""):
    """A float interval ``[low, high]``, or ``[]`` for none."""
    return field(default=tuple(float(x) for x in default), metadata=_meta("interval", help, lo=lo, hi=hi, optional=True))


def vectors(default, dim, lo=None, hi=None, help=""):
    """A non-empty choice list of ``dim``-vectors (colours, footprints)."""
    value = tuple(tuple(float(x) for x in v) for v in default)
    return field(default=value, metadata=_meta("vectors", help, dim=dim, lo=lo, hi=hi))


def strings(default=(), help=""):
    return field(default=tuple(default), metadata=_meta("strings", help))


def table_of_int_intervals(help=""):
    """A table ``name = [low, high]`` (per-object overrides)."""
    return field(default_factory=dict, metadata=_meta("table_int_interval", help))


def _is_number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(float(x))


_NUMERIC = {"interval", "int_interval", "number", "integer", "numbers"}


def toml_literal(text: str, fallback):
    """The value the TOML literal ``text`` spells (``3e-3``, ``[0.2, 0.8]``, ``true``); ``fallback`` when it spells none."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return fallback


def _from_text(kind: str, value):
    """A command-line string as the TOML value it spells (``3e-3``, ``[0.2, 0.8]``, ``0.2,0.8``, ``yes``)."""
    if kind == "flag":
        words = {"true": True, "false": False, "yes": True, "no": False, "1": True, "0": False}
        return words.get(value.strip().lower(), value)
    if kind in ("strings", "choices"):
        return [v.strip() for v in value.split(",") if v.strip()]
    if kind in _NUMERIC:
        text = value.strip()
        if "," in text and not text.startswith("["):
            text = f"[{text}]"
        return toml_literal(text, value)
    return value


def _check_range(where, x, lo, hi, gt=None):
    if gt is not None and x <= gt:
        raise ConfigError(f"{where}: {x} must be above {gt}")
    if lo is not None and x < lo:
        raise ConfigError(f"{where}: {x} is below the minimum {lo}")
    if hi is not None and x > hi:
        raise ConfigError(f"{where}: {x} is above the maximum {hi}")


def _convert(where, meta, value):
    """``value`` checked against the field declaration ``meta`` and in its canonical type (tuples, floats)."""
    kind = meta["kind"]
    lo, hi = meta.get("lo"), meta.get("hi")
    if isinstance(value, str) and kind not in ("text", "choice"):
        value = _from_text(kind, value)
    if kind in ("interval", "int_interval"):
        want_int = kind == "int_interval"
        if meta.get("optional") and isinstance(value, (list, tuple)) and len(value) == 0:
            return ()
        if _is_number(value):
            value = [value, value]
        if not isinstance(value, (list, tuple)) or len(value) != 2 or not all(_is_number(v) for v in value):
            raise ConfigError(f"{where}: expected an interval [low, high] of numbers, got {value!r}")
        if want_int and not all(float(v).is_integer() for v in value):
            raise ConfigError(f"{where}: expected whole numbers [low, high], got {value!r}")
        pair = tuple(int(v) for v in value) if want_int else tuple(float(v) for v in value)
        if pair[0] > pair[1]:
            raise ConfigError(f"{where}: low {pair[0]} is above high {pair[1]}; write [low, high]")
        for v in pair:
            _check_range(where, v, lo, hi, meta.get("gt"))
        return pair
    if kind in ("number", "integer"):
        if not _is_number(value):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        if kind == "integer":
            if not float(value).is_integer():
                raise ConfigError(f"{where}: expected a whole number, got {value!r}")
            value = int(value)
        else:
            value = float(value)
        _check_range(where, value, lo, hi, meta.get("gt"))
        return value
    if kind == "flag":
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if kind == "text":
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    if kind == "choice":
        if not isinstance(value, str) or value.upper() not in {o.upper() for o in meta["options"]}:
            raise ConfigError(f"{where}: {value!r} is not one of {', '.join(map(repr, meta['options']))}")
        return next(o for o in meta["options"] if o.upper() == value.upper())
    if kind == "choices":
        if isinstance(value, str):
            value = [value]
        if not isinstance(value, (list, tuple)) or not value:
            raise ConfigError(f"{where}: expected a non-empty list out of {', '.join(map(repr, meta['options']))}")
        return tuple(_convert(where, {"kind": "choice", "options": meta["options"]}, v) for v in value)
    if kind == "strings":
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
            raise ConfigError(f"{where}: expected a list of strings, got {value!r}")
        return tuple(value)
    if kind == "numbers":
        if not isinstance(value, (list, tuple)) or not all(_is_number(v) for v in value):
            raise ConfigError(f"{where}: expected a list of numbers, got {value!r}")
        if len(value) < meta.get("min_len", 0):
            raise ConfigError(f"{where}: expected at least {meta['min_len']} number(s), got {list(value)!r}")
        for v in value:
            _check_range(where, float(v), lo, hi)
        return tuple(float(v) for v in value)
    if kind == "vectors":
        dim = meta["dim"]
        if not isinstance(value, (list, tuple)) or not value:
            raise ConfigError(f"{where}: expected a non-empty list of {dim}-number lists, got {value!r}")
        out = []
        for v in value:
            if not isinstance(v, (list, tuple)) or len(v) != dim or not all(_is_number(x) for x in v):
                raise ConfigError(f"{where}: each entry must be a list of {dim} numbers, got {v!r}")
            for x in v:
                _check_range(where, float(x), lo, hi)
            out.append(tuple(float(x) for x in v))
        return tuple(out)
    if kind == "table_int_interval":
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a table name = [low, high]")
        return {str(k): _convert(f"{where}.{k}", {"kind": "int_interval", "lo": 0, "hi": None}, v) for k, v in value.items()}
    raise AssertionError(kind)


class Section:
    """Base of a section dataclass: making one (directly, by :func:`build_section` or by
    ``dataclasses.replace``) checks every declared field, stores it in its canonical type, then
    runs :meth:`validate`. ``section`` names it in errors (``[section] key``)."""

    section: ClassVar[str] = ""

    def __post_init__(self):
        for f in dataclasses.fields(self):
            if "kind" in f.metadata:
                object.__setattr__(self, f.name, _convert(f"[{self.section}] {f.name}", f.metadata, getattr(self, f.name)))
        self.validate()

    def validate(self) -> None:
        """Checks across fields; raise :class:`ConfigError` naming the keys."""


def convert_table(cls, table: dict | None, section: str) -> dict:
    """The TOML ``table`` of ``[section]`` with every key known to ``cls`` and every value checked and converted."""
    known = {f.name: f for f in dataclasses.fields(cls)}
    out = {}
    for key, value in dict(table or {}).items():
        if key not in known:
            close = difflib.get_close_matches(key, known, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else f"; known keys: {', '.join(sorted(known))}"
            raise ConfigError(f"[{section}] {key}: unknown key{hint}")
        meta = known[key].metadata
        out[key] = _convert(f"[{section}] {key}", meta, value) if "kind" in meta else value
    return out


def build_section(cls, table: dict | None, section: str):
    """The dataclass ``cls`` from the TOML ``table`` of ``[section]``, every key checked."""
    obj = cls(**convert_table(cls, table, section))
    check = getattr(obj, "validate", None)
    if check is not None and not isinstance(obj, Section):  # a Section validated itself
        check()
    return obj


def section_to_dict(obj) -> dict:
    """A section dataclass as plain TOML-ready values (tuples become lists)."""

    def plain(v):
        if isinstance(v, tuple):
            return [plain(x) for x in v]
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        return v

    return {f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        escaped = v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
        return f'"{escaped}"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _toml_key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else _toml_value(k)


def dumps_toml(sections: dict, header: str = "") -> str:
    """TOML text of ``{section: {key: value}}`` (flat sections, inline tables for dicts)."""
    lines = [f"# {line}" for line in header.splitlines()] if header else []
    for name, table in sections.items():
        if lines:
            lines.append("")
        lines.append(f"[{name}]")
        for key, value in table.items():
            lines.append(f"{_toml_key(key)} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"
