"""The built-in schema validator (common/schemas.py, used where jsonschema is absent) agrees with jsonschema."""

import copy

import jsonschema
import numpy as np
import pytest

from bingrasp.common import schemas
from tests.unit import examples

CASES = [
    (schemas.GRASP_LIBRARY_OBJECT, examples.grasp_library_object),
    (schemas.GRASP_LIBRARY_INDEX, examples.grasp_library_index),
    (schemas.SCENE_ANNOTATION, examples.scene_annotation),
]
REPLACEMENTS = ["wide", -1, 2.5, None, True, [], {}, "", 1e9]


def _leaves(doc, path=()):
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(doc, list):
        for k, v in enumerate(doc[:2]):
            yield from _leaves(v, path + (k,))
    yield path


def _set(doc, path, value):
    for key in path[:-1]:
        doc = doc[key]
    doc[path[-1]] = value


@pytest.mark.parametrize("name, make", CASES)
def test_agrees_with_jsonschema_on_mutations(name, make):
    validator = jsonschema.Draft202012Validator(schemas.load_schema(name))
    base = make()
    assert schemas.find_errors(base, name) == []
    rng = np.random.default_rng(0)
    paths = [p for p in _leaves(base) if p]
    checked = invalid = 0
    for path in paths:
        for value in rng.choice(np.array(REPLACEMENTS, dtype=object), size=3, replace=False):
            doc = copy.deepcopy(base)
            _set(doc, path, value)
            ours = schemas.find_errors(doc, name)
            theirs = list(validator.iter_errors(doc))
            assert bool(ours) == bool(theirs), (path, value, ours, [e.message for e in theirs])
            if theirs:
                assert {"/".join(map(str, e.path)) or "(root)" for e in theirs} & {w for w, _ in ours}, (path, value)
                invalid += 1
            checked += 1
    assert checked > 30 and invalid > 15


def test_missing_required_field_is_named():
    doc = examples.grasp_library_object()
    del doc["grasps"][0]["stats"]["wilson_low"]
    errors = schemas.find_errors(doc, schemas.GRASP_LIBRARY_OBJECT)
    assert errors == [("grasps/0/stats", "'wilson_low' is a required property")]
