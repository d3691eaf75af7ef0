"""The file-format contracts: each schema is valid, accepts an example, rejects broken documents."""

import copy

import jsonschema
import pytest

from bingrasp.common import schemas
from tests.unit import examples

CASES = [
    (schemas.GRASP_LIBRARY_OBJECT, examples.grasp_library_object),
    (schemas.GRASP_LIBRARY_INDEX, examples.grasp_library_index),
    (schemas.SCENE_ANNOTATION, examples.scene_annotation),
]


@pytest.mark.parametrize("name, make", CASES)
def test_schema_is_valid_and_accepts_example(name, make):
    jsonschema.Draft202012Validator.check_schema(schemas.load_schema(name))
    schemas.validate(make(), name)


@pytest.mark.parametrize("name, make", CASES)
def test_wrong_format_tag_is_rejected(name, make):
    doc = make()
    doc["format"] = "something.else"
    with pytest.raises(schemas.SchemaError, match="format"):
        schemas.validate(doc, name, source="example.json")


def test_rejections_name_the_field():
    doc = examples.grasp_library_object()
    doc["grasps"][0]["T_obj_grasp"] = [[1, 0, 0], [0, 1, 0]]
    with pytest.raises(schemas.SchemaError, match=r"grasps/0/T_obj_grasp"):
        schemas.validate(doc, schemas.GRASP_LIBRARY_OBJECT, source="cube.json")

    ann = examples.scene_annotation()
    bad = copy.deepcopy(ann)
    bad["grasps"][0]["reason"] = "because"
    with pytest.raises(schemas.SchemaError, match="reason"):
        schemas.validate(bad, schemas.SCENE_ANNOTATION)
    bad = copy.deepcopy(ann)
    bad["instances"][0]["instance_id"] = 0  # 0 is the background in the mask
    with pytest.raises(schemas.SchemaError):
        schemas.validate(bad, schemas.SCENE_ANNOTATION)
    bad = copy.deepcopy(ann)
    bad["grasps"][0]["rect"]["angle_rad"] = 2.0  # outside (-pi/2, pi/2]
    with pytest.raises(schemas.SchemaError):
        schemas.validate(bad, schemas.SCENE_ANNOTATION)


def test_format_versions_match_schemas():
    for name, version in schemas.FORMAT_VERSION.items():
        pattern = schemas.load_schema(name)["properties"]["version"]["pattern"]
        assert pattern.startswith("^" + version.split(".")[0])
