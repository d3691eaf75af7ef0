"""How full a bin is (scene/fill.py) and the sampled fill ([objects] fill_fraction in scene/sampling.py)."""

import math

import numpy as np
import pytest

from bingrasp.common import schemas
from bingrasp.common.config_fields import ConfigError
from bingrasp.scene import fill, sampling, shapes
from bingrasp.scene.carrier_geometry import CarrierSpec
from bingrasp.scene.config import load_config
from bingrasp.scene.library import SceneObject
from bingrasp.scene.plan import InstanceSpec, ScenePlan
from tests.unit import examples

# inner 0.40 x 0.30 m from the floor (z = 0.02) to the rim (z = 0.22): 0.024 m^3
BOX_CARRIER = CarrierSpec("procedural", 0.44, 0.34, 0.22, 0.02, 0.02, 0.0, 0.0, 0.01, (0.2, 0.3, 0.8), 0.5)


def _body(category, size, centre, rotation=np.eye(3)):
    v, f = shapes.box(size)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = rotation, centre
    return InstanceSpec(0, category, "box" if category == "object" else "flips", None, 3, v, f, T)


def _plan(carrier, instances, sampled=None):
    return ScenePlan(carrier, None, instances, [], None, 0.0, (0.0, 0.0, 0.0), sampled=sampled or {})


def _objects():
    box = shapes.box((0.08, 0.08, 0.08))
    cyl = shapes.cylinder(0.03, 0.1)
    return [SceneObject("box", "box", 3, *box, None, "", {}), SceneObject("cyl", "cyl", 4, *cyl, None, "", {})]


def test_inner_volume_of_a_box_and_of_a_drafted_carrier():
    assert fill.inner_volume(BOX_CARRIER) == pytest.approx(0.4 * 0.3 * 0.2, rel=1e-12)
    draft = CarrierSpec("procedural", 0.44, 0.34, 0.22, 0.02, 0.02, math.radians(3.0), 0.0, 0.01, (0.2, 0.3, 0.8), 0.5)
    a, b, t, depth = 0.2, 0.15, math.tan(math.radians(3.0)), 0.2  # half sizes at the rim, shrinking by t per metre down
    exact = 4 * (a * b * depth - (a + b) * t * depth**2 / 2 + t**2 * depth**3 / 3)
    assert fill.inner_volume(draft) == pytest.approx(exact, rel=1e-12)
    assert fill.inner_volume(draft) < fill.inner_volume(BOX_CARRIER)
    steep = CarrierSpec("procedural", 0.44, 0.34, 0.22, 0.02, 0.02, math.radians(45.0), 0.0, 0.01, (0.2, 0.3, 0.8), 0.5)
    a_hi = 0.15  # the y walls meet 0.15 m below the rim: the section is clipped to zero below that
    clipped = 4 * (a * b * a_hi - (a + b) * a_hi**2 / 2 + a_hi**3 / 3)
    assert fill.inner_volume(steep) == pytest.approx(clipped, rel=1e-4)


def test_fill_report_known_answers():
    tilted = sampling.random_rotation(np.random.default_rng(3))
    instances = [
        _body("object", (0.1, 0.1, 0.1), (0.0, 0.0, 0.07)),  # on the floor
        _body("object", (0.1, 0.1, 0.1), (0.0, 0.0, 0.17)),  # stacked on it: its top at the rim
        _body("object", (0.05, 0.04, 0.03), (0.1, 0.05, 0.05), tilted),  # leaning, its volume unchanged
        _body("packaging", (0.02, 0.02, 0.01), (-0.1, 0.0, 0.03)),
        _body("distractor", (0.2, 0.2, 0.2), (0.0, 0.1, 0.5)),  # not an object: counted nowhere
    ]
    out = fill.fill_report(_plan(BOX_CARRIER, instances))
    assert out["objects"] == 3
    assert out["volume_fraction"] == pytest.approx((2e-3 + 6e-5) / 0.024, rel=1e-9)
    assert out["object_volume_m3"] == pytest.approx(2.06e-3, rel=1e-9)
    assert out["height_fraction"] == pytest.approx(1.0, rel=1e-9)  # the highest object vertex at the rim
    assert out["packaging_volume_fraction"] == pytest.approx(4e-6 / 0.024, rel=1e-9)
    assert out["inner_volume_m3"] == pytest.approx(0.024, rel=1e-12)
    assert "target_volume_fraction" not in out
    settled = instances[1].T_world_drop.copy()
    settled[2, 3] = 0.07  # physics moved it beside the first one: the settled pose counts
    settled[0, 3] = 0.12
    instances[1].T_world_settled = settled
    lower = fill.fill_report(_plan(BOX_CARRIER, instances, {"fill": {"target_volume_fraction": 0.3}}))
    assert lower["height_fraction"] == pytest.approx(0.5, rel=1e-9) and lower["target_volume_fraction"] == 0.3
    empty = fill.fill_report(_plan(BOX_CARRIER, []))
    assert empty["objects"] == 0 and empty["volume_fraction"] == 0.0 and empty["height_fraction"] == 0.0


def test_fill_block_is_schema_valid_in_an_annotation():
    doc = examples.scene_annotation()
    doc["fill"] = fill.fill_report(
        _plan(BOX_CARRIER, [_body("object", (0.1, 0.1, 0.1), (0.0, 0.0, 0.07))], {"fill": {"target_volume_fraction": 0.2}})
    )
    assert schemas.find_errors(doc, schemas.SCENE_ANNOTATION) == []
    del doc["fill"]["volume_fraction"]
    assert schemas.find_errors(doc, schemas.SCENE_ANNOTATION) == [("fill", "'volume_fraction' is a required property")]
    del doc["fill"]
    assert schemas.find_errors(doc, schemas.SCENE_ANNOTATION) == []  # optional: older annotations have none


# instance kinds (b box, c cyl, f flips, p crumpled, d distractor) and sums of the drop positions, camera position and
# masses of sample_plan(load_config(), _small_objects(), default_rng(seed)), recorded before [objects] fill_fraction
BEFORE_FILL = {
    0: ("fcffffbcffpfffbfffbffffffffff", 8.700964707, 1.534587429, 0.303524784),
    1: ("ffcfcfffdffcfpffffffbfbdpfffffbf", 18.540191179, 1.167102593, 0.324759164),
    2: ("ffpfffffbffpffcfpfb", 6.145859134, 0.799047903, 0.195124586),
}


def _small_objects():
    box = shapes.box((0.05, 0.04, 0.03))
    cyl = shapes.cylinder(0.02, 0.06)
    return [SceneObject("box", "box", 3, *box, None, "", {}), SceneObject("cyl", "cyl", 4, *cyl, None, "", {})]


@pytest.mark.parametrize("seed", sorted(BEFORE_FILL))
def test_default_config_samples_the_same_scenes_as_before(seed):
    cfg = load_config()
    assert cfg.objects.fill_fraction == (0.0, 0.0)
    p = sampling.sample_plan(cfg, _small_objects(), np.random.default_rng(seed))
    letters = {"box": "b", "cyl": "c", "flips": "f", "crumpled": "p"}
    kinds = "".join("d" if i.category == "distractor" else letters[i.kind] for i in p.instances)
    kinds_then, pos, cam, mass = BEFORE_FILL[seed]
    assert kinds == kinds_then
    assert float(sum(i.T_world_obj[:3, 3].sum() for i in p.instances)) == pytest.approx(pos, abs=1e-8)
    assert float(p.camera.T_world_cam[:3, 3].sum()) == pytest.approx(cam, abs=1e-8)
    assert float(sum(i.mass_kg for i in p.instances)) == pytest.approx(mass, abs=1e-8)
    assert "fill" not in p.sampled and "target_volume_fraction" not in sampling.plan_metadata(p)["fill"]


def test_fill_fraction_adds_objects_up_to_the_target():
    cfg = load_config(None, ["objects.fill_fraction=[0.2, 0.2]", "objects.total_count=[1, 500]", "objects.count_per_object=[0, 200]"])
    objects = _objects()
    largest = max(o.volume for o in objects)
    for seed in range(12):
        plan = sampling.sample_plan(cfg, objects, np.random.default_rng(seed))
        block = sampling.plan_metadata(plan)["fill"]
        share = largest / fill.inner_volume(plan.carrier)
        assert block["target_volume_fraction"] == 0.2 and plan.sampled["fill"] == {"target_volume_fraction": 0.2}
        assert 0.2 <= block["volume_fraction"] < 0.2 + share, (seed, block)
        assert block["objects"] == sum(i.category == "object" for i in plan.instances)
        b = sampling.sample_plan(cfg, objects, np.random.default_rng(seed))
        assert [i.kind for i in b.instances] == [i.kind for i in plan.instances]  # same seed, same scene


def test_fill_stops_at_total_count_and_at_the_per_object_high_end():
    capped = load_config(None, ["objects.fill_fraction=[0.5, 0.9]", "objects.total_count=[1, 3]", "objects.count_per_object=[0, 200]"])
    for seed in range(6):
        plan = sampling.sample_plan(capped, _objects(), np.random.default_rng(seed))
        block = sampling.plan_metadata(plan)["fill"]
        assert block["objects"] == 3 or block["volume_fraction"] >= block["target_volume_fraction"]
        assert 0.5 <= block["target_volume_fraction"] <= 0.9
    per_object = load_config(
        None,
        [
            "objects.fill_fraction=[0.9, 0.9]",
            "objects.total_count=[1, 500]",
            "objects.count_per_object=[0, 2]",
            "objects.counts={cyl = [1, 1]}",
        ],
    )
    rng = np.random.default_rng(0)
    counts = sampling.sample_counts(per_object.objects, _objects(), rng, fill_volume_m3=1.0)  # far more than they can fill
    assert counts == [2, 1]
    assert sampling.sample_counts(per_object.objects, _objects(), rng, fill_volume_m3=0.0) == [0, 1]  # the low ends


def test_fill_fraction_bad_values_are_named():
    with pytest.raises(ConfigError, match="fill_fraction"):
        load_config(None, ["objects.fill_fraction=[0.2, 1.5]"])
    with pytest.raises(ConfigError, match="fill_fraction"):
        load_config(None, ["objects.fill_fraction=[0.3, 0.2]"])
