"""Where the JSON Schemas of bingrasp's file formats live, and a validator.

The schemas in ``schemas/`` are the contract between the writing side (sim/, addon/)
and the reading side (addon/, model/, dataset/). Validation needs the optional
``jsonschema`` package; Blender's Python may lack it, so it is imported on use.
"""

from __future__ import annotations

import json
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


def validate(document: dict, name: str, source: str = "<document>") -> None:
    """Raise :class:`SchemaError` naming ``source`` and the failing field if ``document`` is invalid."""
    import jsonschema  # optional dependency, only where validation is wanted

    validator = jsonschema.Draft202012Validator(load_schema(name))
    errors = sorted(validator.iter_errors(document), key=lambda e: list(e.path))
    if errors:
        first = errors[0]
        where = "/".join(str(p) for p in first.path) or "(root)"
        raise SchemaError(f"{source}: not a valid {name} file at {where}: {first.message} ({len(errors)} error(s))")
