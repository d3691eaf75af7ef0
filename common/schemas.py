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
from functools import cache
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


@cache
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
_SUPPORTED = {
    "$schema",
    "$id",
    "$defs",
    "title",
    "description",
    "type",
    "required",
    "properties",
    "additionalProperties",
    "items",
    "minItems",
    "maxItems",
    "minimum",
    "maximum",
    "exclusiveMinimum",
    "exclusiveMaximum",
    "pattern",
    "const",
    "enum",
    "$ref",
    "minLength",
    "default",
    "examples",
}


def _resolve(root: dict, ref: str) -> dict:
    if not ref.startswith("#/"):
        raise ValueError(f"schema $ref {ref!r}: only local references (#/...) are supported")
    node = root
    for part in ref[2:].split("/"):
        node = node[part]
    return node


def _compile(schema: dict, root: dict, refs: dict):
    """A function ``check(value, path, errors)`` appending (path, message) for each way ``value`` breaks ``schema``.

    Compiled once per schema (the keywords of schemas/ only), so a reader pays
    for the checks, not for interpreting the schema at every node.
    """
    unknown = set(schema) - _SUPPORTED
    if unknown:
        raise ValueError(f"schema keyword(s) {sorted(unknown)} not supported by the built-in validator")
    checks = []
    if "$ref" in schema:
        ref = schema["$ref"]
        if ref not in refs:
            refs[ref] = None  # a placeholder while compiling: references may recurse
            refs[ref] = _compile(_resolve(root, ref), root, refs)
        checks.append(lambda v, path, errors: refs[ref](v, path, errors))
    if "const" in schema:
        const = schema["const"]
        checks.append(lambda v, path, errors: v == const or errors.append((path, f"{v!r} was expected to be {const!r}")))
    if "enum" in schema:
        enum = schema["enum"]
        checks.append(lambda v, path, errors: v in enum or errors.append((path, f"{v!r} is not one of {enum!r}")))
    kinds = schema.get("type")
    kinds = None if kinds is None else (kinds if isinstance(kinds, list) else [kinds])
    tests = None if kinds is None else [_TYPES[k] for k in kinds]
    bounds = [(k, schema[k]) for k in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum") if k in schema]
    min_len, pattern = schema.get("minLength"), re.compile(schema["pattern"]) if "pattern" in schema else None
    min_items, max_items = schema.get("minItems"), schema.get("maxItems")
    items = _compile(schema["items"], root, refs) if isinstance(schema.get("items"), dict) else None
    required = list(schema.get("required", []))
    props = [(key, _compile(sub, root, refs)) for key, sub in schema.get("properties", {}).items()]
    extra = schema.get("additionalProperties")
    extra = _compile(extra, root, refs) if isinstance(extra, dict) else None  # a schema for the keys not in "properties"
    named = {key for key, _ in props}

    def check(value, path, errors):
        for c in checks:
            c(value, path, errors)
        if tests is not None and not any(t(value) for t in tests):
            errors.append((path, f"{value!r} is not of type {' or '.join(repr(k) for k in kinds)}"))
            return
        if bounds and isinstance(value, (int, float)) and not isinstance(value, bool):
            if isinstance(value, float) and not math.isfinite(value):
                errors.append((path, f"{value!r} is not a finite number"))
            for key, limit in bounds:
                if key == "minimum" and value < limit:
                    errors.append((path, f"{value!r} is less than the minimum of {limit!r}"))
                elif key == "maximum" and value > limit:
                    errors.append((path, f"{value!r} is greater than the maximum of {limit!r}"))
                elif key == "exclusiveMinimum" and value <= limit:
                    errors.append((path, f"{value!r} is less than or equal to the minimum of {limit!r}"))
                elif key == "exclusiveMaximum" and value >= limit:
                    errors.append((path, f"{value!r} is greater than or equal to the maximum of {limit!r}"))
        if isinstance(value, str):
            if min_len is not None and len(value) < min_len:
                errors.append((path, f"{value!r} is shorter than {min_len} character(s)"))
            if pattern is not None and not pattern.search(value):
                errors.append((path, f"{value!r} does not match {pattern.pattern!r}"))
        elif isinstance(value, list):
            if min_items is not None and len(value) < min_items:
                errors.append((path, f"has {len(value)} item(s), fewer than {min_items}"))
            if max_items is not None and len(value) > max_items:
                errors.append((path, f"has {len(value)} item(s), more than {max_items}"))
            if items is not None:
                for k, item in enumerate(value):
                    items(item, path + (k,), errors)
        elif isinstance(value, dict):
            for key in required:
                if key not in value:
                    errors.append((path, f"{key!r} is a required property"))
            for key, sub in props:
                if key in value:
                    sub(value[key], path + (key,), errors)
            if extra is not None:
                for key in value:
                    if key not in named:
                        extra(value[key], path + (key,), errors)

    return check


@cache
def _validator(name: str):
    schema = load_schema(name)
    return _compile(schema, schema, {})


def find_errors(document, name: str) -> list[tuple[str, str]]:
    """(field path like ``grasps/0/width_m``, message) of every schema violation, in document order.

    A small validator of its own (the keywords schemas/ uses), so Blender's Python,
    which has no jsonschema, checks what it reads exactly as the tests do.
    """
    errors: list = []
    _validator(name)(document, (), errors)
    return [("/".join(str(p) for p in path) or "(root)", message) for path, message in errors]


def validate(document: dict, name: str, source: str = "<document>") -> None:
    """Raise :class:`SchemaError` naming ``source`` and the failing field if ``document`` is invalid."""
    errors = find_errors(document, name)
    if errors:
        where, message = errors[0]
        raise SchemaError(f"{source}: not a valid {name} file at {where}: {message} ({len(errors)} error(s))")
