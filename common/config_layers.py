"""Where config values come from: presets, TOML files, ``--set`` and command-line flags, in layers (stdlib only).

Every command builds its config the same way: a list of layers ``(origin, {section: {key:
value}})``, later layers winning key by key, each key and value checked in the layer it comes
from (so an error names the preset, the file or the command line), then each section made once
(:mod:`.config_fields` declares and checks the fields).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from .config_fields import ConfigError, convert_table, toml_literal
from .toml_files import read_toml

Layer = tuple[str, dict]  # (origin, {section: {key: value}})


def read_tables(path: str | Path) -> dict:
    """The ``{section: {key: value}}`` tables of the TOML file at ``path``; a top-level plain value is an error."""
    path = Path(path).expanduser()
    doc = read_toml(path, ConfigError)
    for name, table in doc.items():
        if not isinstance(table, dict):
            raise ConfigError(f"{path}: top-level key {name!r} must be a [{name}] table")
    return doc


def file_layer(path: str | Path | None, only: tuple = ()) -> list[Layer]:
    """The TOML file at ``path`` as a layer (none without a path); ``only``: keep just these sections."""
    if path is None:
        return []
    tables = read_tables(path)
    if only:
        tables = {name: table for name, table in tables.items() if name in only}
    return [(str(Path(path).expanduser()), tables)]


def parse_override(text_value: str) -> tuple[str, str, object]:
    """``section.key=value`` (value in TOML syntax; bare words are strings) -> (section, key, value)."""
    if "=" not in text_value or "." not in text_value.split("=", 1)[0]:
        raise ConfigError(f"--set {text_value!r}: write section.key=value, e.g. --set render.samples=8")
    lhs, rhs = text_value.split("=", 1)
    section, key = (p.strip() for p in lhs.split(".", 1))
    return section, key, toml_literal(rhs.strip(), rhs.strip())


def set_tables(items) -> dict:
    """``--set section.key=value`` items as ``{section: {key: value}}`` (values in TOML syntax; bare words are strings)."""
    tables: dict = {}
    for item in items or ():
        section, key, value = parse_override(item)
        tables.setdefault(section, {})[key] = value
    return tables


def merge_layers(sections: dict, layers: list[Layer], passthrough: tuple = ()) -> dict:
    """``{section: {key: value}}`` over all layers, later ones winning key by key; keys of ``sections``
    (name -> dataclass) checked and converted in their layer, ``passthrough`` sections (checked by
    their owner) merged as given, any other section an error naming its layer."""
    merged = {name: {} for name in (*sections, *passthrough)}
    for origin, tables in layers:
        for name, table in (tables or {}).items():
            if name not in merged:
                known = ", ".join(f"[{s}]" for s in merged)
                raise ConfigError(f"{origin}: unknown section [{name}]; known: {known}")
            if not isinstance(table, dict):
                raise ConfigError(f"{origin}: '{name}' must be a section [{name}], not a value")
            if name in sections:
                try:
                    table = convert_table(sections[name], table, name)
                except ConfigError as err:
                    raise ConfigError(f"{origin}: {err}") from None
            merged[name].update(table)
    return merged


def add_section_arguments(parser, cls, title: str | None = None, skip: tuple = ()) -> None:
    """One ``--field-name`` flag per field of the section dataclass ``cls`` (default None: not given).

    Values stay strings here; the config build checks them with the rest of the command line's
    layer (:func:`given_arguments`), so a bad one gets the same message as in a TOML file."""
    group = parser.add_argument_group(title) if title else parser
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        meta = f.metadata
        flag = "--" + f.name.replace("_", "-")
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        shown = list(default) if isinstance(default, tuple) else default
        options = f"; one of {', '.join(meta['options'])}" if meta.get("kind") == "choice" else ""
        help_text = f"{meta.get('help', '')}{options} (default {shown!r})".replace("%", "%%")  # argparse formats help with %
        if meta.get("kind") == "flag":
            group.add_argument(flag, dest=f.name, action=argparse.BooleanOptionalAction, default=None, help=help_text)
        else:
            group.add_argument(flag, dest=f.name, default=None, metavar=f.name.upper(), help=help_text)


def given_arguments(args: argparse.Namespace, cls) -> dict:
    """The fields of ``cls`` given on the command line (flags of :func:`add_section_arguments`)."""
    return {f.name: getattr(args, f.name) for f in dataclasses.fields(cls) if getattr(args, f.name, None) is not None}
