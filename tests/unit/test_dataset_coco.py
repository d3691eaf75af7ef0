"""COCO export loads in pycocotools; COCOeval of the ground truth against itself gives AP 1."""

import contextlib
import io
import json

import numpy as np
import pytest
from pycocotools import mask as mask_utils
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval

from bingrasp.dataset.config import ExportConfig
from bingrasp.dataset.export import export
from bingrasp.dataset.reader import Dataset
from bingrasp.scene.synthetic import SyntheticConfig, make_dataset


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    root = make_dataset(tmp_path_factory.mktemp("coco") / "ds", SyntheticConfig(scenes=4, width=128, height=96, seed=5, packaging=(2, 4)))
    out = root.parent / "coco"
    summary = export(Dataset(root), out, ExportConfig(format="coco"))
    return root, out, summary


def _quiet(fn, *args):
    with contextlib.redirect_stdout(io.StringIO()):
        return fn(*args)


@pytest.mark.parametrize("iou_type", ["segm", "bbox"])
def test_cocoeval_ground_truth_scores_ap_one(exported, iou_type):
    _, out, summary = exported
    gt = _quiet(COCO, str(out / "annotations.json"))
    assert len(gt.getImgIds()) == summary["images"] == 4
    results = [
        {"image_id": a["image_id"], "category_id": a["category_id"], "segmentation": a["segmentation"], "bbox": a["bbox"], "score": 1.0}
        for a in gt.dataset["annotations"]
    ]
    dt = _quiet(gt.loadRes, results)
    ev = COCOeval(gt, dt, iou_type)
    _quiet(ev.evaluate)
    _quiet(ev.accumulate)
    _quiet(ev.summarize)
    assert ev.stats[0] == pytest.approx(1.0)  # AP @ IoU 0.50:0.95
    assert ev.stats[1] == pytest.approx(1.0)  # AP @ IoU 0.50


def test_annotations_match_the_masks(exported):
    root, out, _ = exported
    doc = json.loads((out / "annotations.json").read_text())
    ids = [a["id"] for a in doc["annotations"]]
    assert len(ids) == len(set(ids)) and min(ids) == 1
    assert [c["name"] for c in doc["categories"]] == ["box_small", "box_long", "box_flat"]  # library order
    images = {im["id"]: im for im in doc["images"]}
    ds = Dataset(root)
    scenes = {s.scene_id: s for s in ds.scenes()}
    n_objects = 0
    for a in doc["annotations"]:
        scene = scenes[a["bingrasp_scene_id"]]
        mask = scene.instance_mask() == a["bingrasp_instance_id"]
        assert images[a["image_id"]]["width"] == scene.width and images[a["image_id"]]["height"] == scene.height
        decoded = mask_utils.decode(a["segmentation"]).astype(bool)
        np.testing.assert_array_equal(decoded, mask)
        rows, cols = np.nonzero(mask)
        assert a["bbox"] == [cols.min(), rows.min(), cols.max() - cols.min() + 1, rows.max() - rows.min() + 1]
        assert a["area"] == mask.sum() and a["iscrowd"] == 0
        assert doc["categories"][a["category_id"] - 1]["name"] == a["object_id"]
    for scene in scenes.values():
        n_objects += sum(1 for i in scene.instances("object") if i["visible_pixels"] > 0)
    assert len(doc["annotations"]) == n_objects
    assert (out / "images" / "scene_000000.png").is_file()


def test_packaging_category_is_optional(exported, tmp_path):
    root, _, plain = exported
    summary = export(Dataset(root), tmp_path / "coco_pack", ExportConfig(format="coco", include_packaging=True))
    doc = json.loads((tmp_path / "coco_pack" / "annotations.json").read_text())
    assert doc["categories"][-1]["name"] == "packaging"
    n_pack = sum(1 for a in doc["annotations"] if a["category_id"] == doc["categories"][-1]["id"])
    assert n_pack > 0 and summary["annotations"] == plain["annotations"] + n_pack
