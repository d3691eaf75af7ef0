"""Foreground occluders in training crops (model/occluders.py, model/augment.py): geometry, depth and labels."""

import numpy as np
import pytest

from bingrasp.common.dataset_layout import scene_dirs
from bingrasp.model.augment import AugmentConfig, make_sample
from bingrasp.model.data import load_scene
from bingrasp.model.depth_io import Normaliser
from bingrasp.model.occluders import NEARER_M, NEAREST_M, clear_of, paste_occluder
from bingrasp.scene.synthetic import make_dataset, top_down_plane


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return make_dataset(
        tmp_path_factory.mktemp("synth") / "ds",
        top_down_plane(scenes=3, width=192, height=144, focal_px=185.0, camera_distance_m=(0.6, 0.6), seed=4),
    )


def test_an_occluder_enters_across_the_border_nearer_than_everything():
    rng = np.random.default_rng(0)
    depth = np.random.default_rng(1).uniform(0.8, 0.95, (96, 96)).astype(np.float32)
    depth[40:50, 40:50] = 0.0  # a hole stays a hole unless the occluder covers it
    shares = []
    for _ in range(50):
        out, mask = paste_occluder(rng, depth, focal_px=300.0)
        assert mask.any() and not mask.all()
        border = np.concatenate([mask[0], mask[-1], mask[:, 0], mask[:, -1]])
        assert border.any()  # it reaches in from outside the view
        nearest = float(depth[depth > 0].min())
        assert out[mask].max() <= nearest - NEARER_M[0] + 1e-6 and out[mask].min() >= NEAREST_M - 1e-6
        np.testing.assert_array_equal(out[~mask], depth[~mask])  # the rest of the crop untouched
        shares.append(mask.mean())
    assert 0.05 < float(np.median(shares)) < 0.4  # a part of the view, not all of it
    a, b = paste_occluder(np.random.default_rng(7), depth, 300.0), paste_occluder(np.random.default_rng(7), depth, 300.0)
    np.testing.assert_array_equal(a[0], b[0])  # seeded


def test_grasps_touching_an_occluder_are_known_answers():
    mask = np.zeros((60, 60), bool)
    mask[:, 40:] = True  # an occluder over the right third
    rects = np.array(
        [
            [15.0, 30.0, 0.0, 10.0, 5.0],  # far left: clear
            [45.0, 30.0, 0.0, 10.0, 5.0],  # centred on it
            [33.0, 30.0, 0.0, 10.0, 5.0],  # a finger (x 38) within the 3 px margin of it (x 40)
            [30.0, 30.0, np.pi / 2, 10.0, 5.0],  # turned: its corners reach x 32.5, clear
        ]
    )
    assert clear_of(rects, mask).tolist() == [True, False, False, True]
    assert clear_of(rects, mask, margin_px=0).tolist() == [True, False, True, True]
    assert clear_of(np.zeros((0, 5)), mask).shape == (0,)
    assert [bool(clear_of(r[None], mask)[0]) for r in rects] == clear_of(rects, mask).tolist()  # a batch as one at a time
    off = np.array([[-30.0, 30.0, 0.0, 10.0, 5.0], [30.0, -30.0, 0.0, 10.0, 5.0]])  # wholly outside the crop: clear
    assert clear_of(off, mask).tolist() == [True, True]


def test_no_grasp_is_taught_on_or_beside_an_occluder(dataset):
    norm = Normaliser()
    cfg = AugmentConfig(crop_size=96, occluders=1.0, focus_grasps=1.0)
    rng = np.random.default_rng(5)
    pasted = 0
    for folder in scene_dirs(dataset):
        scene = load_scene(folder)
        for _ in range(8):
            sample = make_sample(scene, rng, cfg, norm, 150.0)
            assert sample.occluder is not None and sample.occluder.any()
            pasted += 1
            assert not (sample.y[0][sample.occluder] > 0).any()  # no positive label on it
            assert clear_of(sample.rects, sample.occluder).all()  # no teaching grasp whose hand touches it
    assert pasted == 24
    plain = make_sample(load_scene(scene_dirs(dataset)[0]), np.random.default_rng(5), AugmentConfig(crop_size=96), norm, 150.0)
    assert plain.occluder is None
    with pytest.raises(ValueError, match="occluders"):
        AugmentConfig(occluders=1.5)


def test_occluders_leave_other_runs_unchanged(dataset):
    """At 0 no number is drawn for them, so a training without occluders keeps its random stream."""
    scene = load_scene(scene_dirs(dataset)[1])
    norm = Normaliser()
    a = make_sample(scene, np.random.default_rng(9), AugmentConfig(crop_size=96, occluders=0.0), norm, 150.0)
    b = make_sample(scene, np.random.default_rng(9), AugmentConfig(crop_size=96), norm, 150.0)
    np.testing.assert_array_equal(a.x, b.x)
    c = make_sample(scene, np.random.default_rng(9), AugmentConfig(crop_size=96, occluders=1e-9), norm, 150.0)
    assert c.occluder is None and not np.array_equal(a.x, c.x)  # one draw more, then the same decision: no occluder
