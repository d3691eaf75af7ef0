"""Training labels with distractors (model/data.py): no positive on a distractor pixel in the "negative" mode.

A synthetic scene gets a distractor planted over part of a positive grasp's painted region
(the centre third of its rectangle, model/maps.py); "negative" drops that grasp so the
rasterised quality is 0 on every distractor pixel, "ignore" keeps it (and paints it).
"""

import json

import numpy as np
import pytest

from bingrasp.common import png
from bingrasp.common.dataset_layout import load_annotation, scene_dirs
from bingrasp.model.data import GraspFilter, load_scene, touches_pixels
from bingrasp.model.maps import rasterise
from bingrasp.scene.synthetic import make_dataset, top_down_plane


@pytest.fixture(scope="module")
def planted(tmp_path_factory):
    """(scene folder, distractor id, rect of the covered grasp): a distractor block over the edge of one painted positive."""
    root = make_dataset(
        tmp_path_factory.mktemp("synth") / "ds",
        top_down_plane(scenes=2, width=192, height=144, focal_px=185.0, camera_distance_m=(0.6, 0.6), seed=4),
    )
    for folder in scene_dirs(root):
        scene = load_scene(folder, GraspFilter(distractors="ignore"))
        if len(scene.rects):
            break
    rect = scene.rects[0]
    painted = rasterise(rect[None], scene.shape).quality > 0
    rows, cols = np.nonzero(painted)
    doc = load_annotation(folder)
    new_id = max(i["instance_id"] for i in doc["instances"]) + 1
    mask = png.read_png(folder / doc["files"]["instance_mask"]).astype(np.uint16)
    # a block over the painted pixels farthest from the centre pixel (the grasp centre stays on its object)
    far = np.argmax((cols + 0.5 - rect[0]) ** 2 + (rows + 0.5 - rect[1]) ** 2)
    r0, c0 = rows[far], cols[far]
    mask[max(r0 - 2, 0) : r0 + 3, max(c0 - 2, 0) : c0 + 3] = new_id
    mask[int(rect[1]), int(rect[0])] = scene.instance_mask[int(rect[1]), int(rect[0])]
    png.write_png(folder / doc["files"]["instance_mask"], mask)
    doc["instances"].append(
        {
            "instance_id": new_id,
            "object_id": None,
            "category": "distractor",
            "kind": "distractor_wedge",
            "class_id": 9,
            "T_cam_obj": np.eye(4).tolist(),
            "bbox": [int(c0) - 2, int(r0) - 2, 5, 5],
            "visible_pixels": 25,
            "visible_fraction": 1.0,
        }
    )
    (folder / "annotation.json").write_text(json.dumps(doc))
    return folder, new_id, rect


def test_negative_mode_leaves_no_positive_on_a_distractor_pixel(planted):
    folder, new_id, rect = planted
    kept = load_scene(folder, GraspFilter(distractors="ignore"))
    masked = load_scene(folder, GraspFilter())  # "negative" is the default
    assert masked.distractor_ids == (new_id,) and kept.distractor_ids == (new_id,)
    on = masked.distractor_mask()
    assert on.sum() > 0
    q_kept = rasterise(kept.rects, kept.shape, kept.targets).quality
    q_masked = rasterise(masked.rects, masked.shape, masked.targets).quality
    assert q_kept[on].max() > 0  # the planted block really sits on a painted positive: the test can fail
    assert q_masked[on].max() == 0  # no distractor pixel is a positive
    assert len(masked.rects) == len(kept.rects) - int(touches_pixels(kept.rects, on).sum()) and len(masked.rects) < len(kept.rects)
    assert not any(np.allclose(r, rect) for r in masked.rects)
    assert len(masked.targets) == len(masked.rects) == len(masked.object_ids) == len(masked.instance_ids)


def test_without_distractors_nothing_changes_and_bad_mode_is_refused(planted):
    folder, _, _ = planted
    other = next(f for f in scene_dirs(folder.parent.parent) if f != folder)
    a, b = load_scene(other, GraspFilter()), load_scene(other, GraspFilter(distractors="ignore"))
    assert a.distractor_ids == () and np.array_equal(a.rects, b.rects)
    assert load_scene(other, GraspFilter(), with_mask=False).instance_mask is None
    with pytest.raises(ValueError, match="distractors must be one of"):
        GraspFilter(distractors="mask")
