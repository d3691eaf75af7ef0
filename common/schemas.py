"""Where the JSON Schemas of bingrasp's file formats live, and a validator.

The schemas in ``schemas/`` are the contract between the writing side (sim/, addon/)
and the reading side (addon/, model/, dataset/). :func:`validate` is a small validator
of the keywords those schemas use, so it runs in Blender's Python (no jsonschema
there); the tests check it agrees with jsonschema on valid and broken documents.
"""

from __future__ import annotations

import json
import math
import re
from functools import lru_cache
from pathlib import Path

SCHEMA_DIR = Path(__file__).resolve().parent.parent / "schemas"

GRASP_LIBRARY_OBJECT = "grasp_library_object"
GRASP_LIBRARY_INDEX = "grasp_library_index"
SCENE_ANNOTATION = "scene_annotation"

FORMAT_VERSION = {
    GRASP_LIBRARY_OBJECT: "1.0",
    GRASP_LIBRARY_INDEX: "1.0",
    SCENE_ANNOTATION: "1.0",
}


@lru_cache(maxsize=None)
def load_schema(name: str) -> dict:
    """The parsed JSON Schema ``schemas/<name>.schema.json``."""
    path = SCHEMA_DIR / f"{name}.schema.json"
    if not path.is_file():
        raise FileNotFoundError(f"no schema named {name!r} at {path}")
    return json.loads(path.read_text(encoding="utf-8"))


class SchemaError(ValueError):
    """A document does not match its schema; the message names the document and the field."""


_TYPES = {
    "object": lambda v: isinstance(v, dict),
    "array": lambda v: isinstance(v, list),
    "string": lambda v: isinstance(v, str),
    "boolean": lambda v: isinstance(v, bool),
    "null": lambda v: v is None,
    "integer": lambda v: (isinstance(v, int) and not isinstance(v, bool)) or (isinstance(v, float) and v.is_integer()),
    "number": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
}
_SUPPORTED = {"$schema", "$id", "$defs", "title", "description", "type", "required", "properties", "items",
              "minItems", "maxItems", "minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum", "pattern",
              "const", "enum", "$ref", "minLength", "default", "examples"}


def _resolve(root: dict, ref: str) -> dict:
    if not ref.startswith("#/"):
        raise ValueError(f"schema $ref {ref!r}: only local references (#/...) are supported")
    node = root
    for part in ref[2:].split("/"):
        node = node[part]
    return node


def _check(value, schema: dict, root: dict, path: list, errors: list) -> None:
    """Append (path, message) for every way ``value`` breaks ``schema`` (the keywords of schemas/ only)."""
    unknown = set(schema) - _SUPPORTED
    if unknown:
        raise ValueError(f"schema keyword(s) {sorted(unknown)} not supported by the built-in validator")
    if "$ref" in schema:
        _check(value, _resolve(root, schema["$ref"]), root, path, errors)
    if "const" in schema and value != schema["const"]:
        errors.append((path, f"{value!r} was expected to be {schema['const']!r}"))
    if "enum" in schema and value not in schema["enum"]:
        errors.append((path, f"{value!r} is not one of {schema['enum']!r}"))
    if "type" in schema:
        kinds = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
        if not any(_TYPES[k](value) for k in kinds):
            errors.append((path, f"{value!r} is not of type {' or '.join(repr(k) for k in kinds)}"))
            return
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if isinstance(value, float) and not math.isfinite(value) and any(k in schema for k in ("minimum", "maximum")):
            errors.append((path, f"{value!r} is not a finite number"))
        if "minimum" in schema and value < schema["minimum"]:
            errors.append((path, f"{value!r} is less than the minimum of {schema['minimum']!r}"))
        if "maximum" in schema and value > schema["maximum"]:
            errors.append((path, f"{value!r} is greater than the maximum of {schema['maximum']!r}"))
        if "exclusiveMinimum" in schema and value <= schema["exclusiveMinimum"]:
            errors.append((path, f"{value!r} is less than or equal to the minimum of {schema['exclusiveMinimum']!r}"))
        if "exclusiveMaximum" in schema and value >= schema["exclusiveMaximum"]:
            errors.append((path, f"{value!r} is greater than or equal to the maximum of {schema['exclusiveMaximum']!r}"))
    if isinstance(value, str):
        if "minLength" in schema and len(value) < schema["minLength"]:
            errors.append((path, f"{value!r} is shorter than {schema['minLength']} character(s)"))
        if "pattern" in schema and not re.search(schema["pattern"], value):
            errors.append((path, f"{value!r} does not match {schema['pattern']!r}"))
    if isinstance(value, list):
        if "minItems" in schema and len(value) < schema["minItems"]:
            errors.append((path, f"has {len(value)} item(s), fewer than {schema['minItems']}"))
        if "maxItems" in schema and len(value) > schema["maxItems"]:
            errors.append((path, f"has {len(value)} item(s), more than {schema['maxItems']}"))
        if isinstance(schema.get("items"), dict):
            for k, item in enumerate(value):
                _check(item, schema["items"], root, path + [k], errors)
    if isinstance(value, dict):
        for key in schema.get("required", []):
            if key not in value:
                errors.append((path, f"{key!r} is a required property"))
        for key, sub in schema.get("properties", {}).items():
            if key in value:
                _check(value[key], sub, root, path + [key], errors)


def find_errors(document, name: str) -> list[tuple[str, str]]:
    """(field path like ``grasps/0/width_m``, message) of every schema violation, in document order.

    A small validator of its own (the keywords schemas/ uses), so Blender's Python,
    which has no jsonschema, checks what it reads exactly as the tests do.
    """
    schema = load_schema(name)
    errors: list = []
    _check(document, schema, schema, [], errors)
    return [("/".join(str(p) for p in path) or "(root)", message) for path, message in errors]


def validate(document: dict, name: str, source: str = "<document>") -> None:
    """Raise :class:`SchemaError` naming ``source`` and the failing field if ``document`` is invalid."""
    errors = find_errors(document, name)
    if errors:
        where, message = errors[0]
        raise SchemaError(f"{source}: not a valid {name} file at {where}: {message} ({len(errors)} error(s))")
