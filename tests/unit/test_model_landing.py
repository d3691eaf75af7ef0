"""Where predicted grasps land (model/landing.py), counted as benchmarks/bench_distractors.py counts them.

A synthetic tray scene (carrier, packaging, objects) gets one object relabelled as a distractor; a stub network
puts quality bumps of known height on a pixel of each class, so the top-k grasps and their classes are known.
"""

import json

import numpy as np
import pytest

from bingrasp.common.dataset_layout import load_annotation, scene_dirs
from bingrasp.common.intervals import difference_interval, wilson_interval
from bingrasp.model.data import read_instance_mask
from bingrasp.model.depth_io import Normaliser
from bingrasp.model.landing import CLASSES, Landings, count_landings, instance_classes, landing_classes, pixel_shares
from bingrasp.model.postprocess import PostprocessConfig
from bingrasp.scene.synthetic import SyntheticConfig, make_dataset


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """(folder, instance mask, {class: (row, col) deep inside it}, held-out object id) of a scene with a distractor."""
    root = make_dataset(
        tmp_path_factory.mktemp("synth") / "ds", SyntheticConfig(scenes=1, width=192, height=144, objects=(4, 4), packaging=(2, 2), seed=1)
    )
    folder = scene_dirs(root)[0]
    doc = load_annotation(folder)
    objects = [i for i in doc["instances"] if i["category"] == "object"]
    objects[0].update(category="distractor", object_id=None)  # the synthetic maker places none: relabel one
    (folder / "annotation.json").write_text(json.dumps(doc))
    mask = read_instance_mask(folder, doc)
    classes = instance_classes(doc)
    import cv2

    spots = {}
    for cls in CLASSES:
        region = np.isin(mask, [i for i, c in classes.items() if c == cls] + ([0] if cls == "background" else []))
        dist = cv2.distanceTransform(np.pad(region, 1).astype(np.uint8), cv2.DIST_L2, 3)[1:-1, 1:-1]
        spots[cls] = np.unravel_index(int(np.argmax(dist)), dist.shape)
    return folder, mask, spots, objects[1]["object_id"]


def test_classes_of_instances_and_pixels(scene):
    folder, mask, spots, _ = scene
    classes = instance_classes(load_annotation(folder))
    assert sorted(set(classes.values())) == ["carrier", "distractor", "packaging", "target"]
    rects = np.array([[c + 0.5, r + 0.5, 0.0, 10.0, 5.0] for r, c in spots.values()])
    assert landing_classes(rects, mask, classes) == list(CLASSES)
    share = pixel_shares(mask, classes)
    assert sum(share.values()) == pytest.approx(1.0)
    assert share["distractor"] == pytest.approx(np.isin(mask, [i for i, c in classes.items() if c == "distractor"]).mean())


def test_counts_of_a_network_with_known_peaks(scene):
    folder, mask, spots, heldout = scene
    order = ["distractor", "target", "background", "carrier", "packaging"]  # best first
    pts = [spots[c] for c in order]
    assert all(max(abs(a[0] - b[0]), abs(a[1] - b[1])) >= 10 for i, a in enumerate(pts) for b in pts[i + 1 :])

    def predict(x):
        heads = np.zeros((1, 4, *x.shape), np.float32)
        heads[0, 0] = -1.0  # no peak anywhere else
        heads[0, 1] = 1.0
        heads[0, 3] = 0.1
        for height, (r, c) in zip((1.0, 0.9, 0.8, 0.7, 0.6), pts):
            heads[0, 0, max(r - 2, 0) : r + 3, max(c - 2, 0) : c + 3] = height
        return heads

    common = dict(normaliser=Normaliser("median"), width_scale=150.0, post=PostprocessConfig(threshold=0.5))
    land = count_landings(predict, [folder, folder], heldout_objects=(heldout,), top_k=3, **common)
    assert land.images == 2 and land.top1 == {**dict.fromkeys(CLASSES, 0), "distractor": 2}
    assert land.topk == {**dict.fromkeys(CLASSES, 0), "distractor": 2, "target": 2, "background": 2}
    assert land.not_proposed == 0  # no quality threshold: the model's 0.5 would leave the 0.8 peak, not the others
    target_on_held = int(mask[spots["target"]]) in {
        int(i["instance_id"]) for i in load_annotation(folder)["instances"] if i.get("object_id") == heldout
    }
    assert land.heldout_topk == 2 * target_on_held and land.heldout_top1 == 0
    c, n, p, lo, hi = land.share("topk", "distractor")
    assert (c, n) == (2, 6) and p == pytest.approx(1 / 3) and (lo, hi) == pytest.approx(wilson_interval(2, 6))
    all5 = count_landings(predict, [folder], top_k=5, **common)
    assert all5.topk == dict.fromkeys(CLASSES, 1) and all5.not_proposed == 0
    pooled = land.merged(all5)
    assert pooled.images == 3 and pooled.topk["packaging"] == 1 and land.topk["packaging"] == 0
    assert pooled.to_dict()["pixel_share"]["distractor"] == pytest.approx(
        pixel_shares(mask, instance_classes(load_annotation(folder)))["distractor"]
    )


def test_landings_without_grasps_and_the_difference_interval():
    empty = Landings(top_k=5)
    empty.add([], [], dict.fromkeys(CLASSES, 0.2))
    assert empty.not_proposed == 5 and sum(empty.top1.values()) == 0
    assert np.isnan(empty.share("top1", "target")[2])
    d, lo, hi = difference_interval(5, 10, 0, 10)  # Newcombe's hybrid: Wilson (0.2366, 0.7634) and (0, 0.2775)
    assert d == 0.5 and lo == pytest.approx(0.5 - np.hypot(0.5 - 0.23659, 0.27753), abs=1e-4) and hi == pytest.approx(0.76341, abs=1e-4)
    assert difference_interval(3, 10, 3, 10)[1] < 0 < difference_interval(3, 10, 3, 10)[2]


def test_training_chooses_the_distractor_mode():
    from bingrasp.model.config import load_config
    from bingrasp.model.train import grasp_filter

    assert grasp_filter(load_config("quick")).distractors == "negative"
    assert grasp_filter(load_config("quick", overrides={"distractors": "ignore"})).distractors == "ignore"


def test_masked_mode_takes_distractor_pixels_out_of_the_loss(scene):
    import cv2

    from bingrasp.model.augment import AugmentConfig, _cv_matrix, make_sample, view_matrix
    from bingrasp.model.data import GraspFilter, load_scene

    folder, mask, _, _ = scene
    negative, masked = load_scene(folder, GraspFilter()), load_scene(folder, GraspFilter(distractors="masked"))
    (dist,) = masked.distractor_ids
    assert negative.hidden_instances(()) == [] and masked.hidden_instances((), "masked") == [dist]
    assert np.array_equal(negative.rects, masked.rects)  # the same labels as "negative"
    cfg = AugmentConfig(crop_size=144, heldout_margin_px=0, focus_grasps=0.0)
    sample = make_sample(masked, np.random.default_rng(0), cfg, Normaliser("median"), 150.0, [dist], augment=False)
    A = _cv_matrix(view_matrix(np.random.default_rng(0), masked, cfg, False))  # the same crop
    crop = cv2.warpAffine(mask, A, (144, 144), flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE)
    assert (crop == dist).sum() > 10
    assert (sample.weight[crop == dist] == 0).all() and (sample.weight[crop != dist] > 0).all()
