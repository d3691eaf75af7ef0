"""The Jacquard export read as GG-CNN's loader reads Jacquard (issue 18, case 5).

GG-CNN's ``JacquardDataset`` (and the loaders forked from it) reads ``*_grasps.txt`` lines
``x;y;theta;opening;jaw`` as ``Grasp(center=(y, x), angle=-theta, length=opening, width=jaw)``,
scales the rectangles by ``output_size / 1024`` and resizes the depth image to
``output_size`` x ``output_size``. Reimplemented here, that reading must put every label on the
surface it was annotated on, and the labels fed back as predictions must match the ground truth
as on real Jacquard (IoU > 0.25, angle within 30 degrees).
"""

import json

import cv2
import numpy as np
import pytest

from bingrasp.common.rects import Rect, iou
from bingrasp.dataset.config import ExportConfig
from bingrasp.dataset.export import export
from bingrasp.dataset.reader import Dataset
from bingrasp.scene.synthetic import SyntheticConfig, make_dataset

OUTPUT_SIZE = 300  # GG-CNN's output_size


def ggcnn_read(grasp_file, output_size=OUTPUT_SIZE) -> list[np.ndarray]:
    """GG-CNN's GraspRectangles.load_from_jacquard_file(scale=output_size / 1024): (4, 2) corners (x, y) each."""
    out = []
    for line in grasp_file.read_text().splitlines():
        x, y, theta, length, width = (float(v) for v in line.split(";"))
        a = -theta / 180.0 * np.pi
        xo, yo = np.cos(a), np.sin(a)
        y1, x1 = y + length / 2 * yo, x - length / 2 * xo
        y2, x2 = y - length / 2 * yo, x + length / 2 * xo
        pts_yx = np.array(
            [
                [y1 - width / 2 * xo, x1 - width / 2 * yo],
                [y2 - width / 2 * xo, x2 - width / 2 * yo],
                [y2 + width / 2 * xo, x2 + width / 2 * yo],
                [y1 + width / 2 * xo, x1 + width / 2 * yo],
            ]
        )
        out.append(pts_yx[:, ::-1] * (output_size / 1024.0))
    return out


def ggcnn_depth(tiff, output_size=OUTPUT_SIZE) -> np.ndarray:
    """DepthImage.from_tiff(...).resize((output_size, output_size)): the whole image to a square."""
    depth = cv2.imread(str(tiff), cv2.IMREAD_UNCHANGED)
    return cv2.resize(depth, (output_size, output_size), interpolation=cv2.INTER_NEAREST), depth.shape


def as_rect(corners_xy: np.ndarray) -> Rect:
    """The loader's rectangle back in bingrasp's convention (index coordinates + 0.5)."""
    return Rect.from_corners(corners_xy + 0.5)


def depth_at(depth: np.ndarray, u: float, v: float) -> float:
    return float(depth[min(int(v), depth.shape[0] - 1), min(int(u), depth.shape[1] - 1)])


def matches(pred: Rect, truths: list[Rect]) -> bool:
    """GG-CNN's rectangle metric: some ground truth within 30 degrees with IoU > 0.25."""
    for t in truths:
        d = abs((pred.angle_rad - t.angle_rad + np.pi / 2) % np.pi - np.pi / 2)
        if d < np.radians(30) and iou(pred.as_array(), t.as_array()) > 0.25:
            return True
    return False


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    base = tmp_path_factory.mktemp("jacquard")
    ds = make_dataset(base / "ds", SyntheticConfig(scenes=6, width=192, height=128, seed=5))
    cfg = ExportConfig(format="jacquard", decimals=4)
    summary = export(Dataset(ds), base / "jac", cfg)
    assert not summary["errors"] and summary["grasps"] > 20
    return Dataset(ds), base / "jac", cfg


def _positives(scene, cfg):
    return [
        Rect.from_annotation(g["rect"]) for g in scene.annotation["grasps"] if g["reachable"] and g["quality"] >= cfg.positive_min_quality
    ]


def test_views_are_1024_square_crops_of_the_carrier_recorded_beside_them(exported):
    dataset, out, _ = exported
    for scene in dataset.scenes():
        folder = out / scene.scene_id
        crop = json.loads((folder / f"{scene.scene_id}_crop.json").read_text())
        x, y, w, h = crop["crop_px"]
        assert w == h and 0 <= x <= scene.width - w and 0 <= y <= scene.height - h and crop["from"] == "carrier"
        assert crop["size_px"] == 1024 and crop["scale"] == pytest.approx(1024 / w)
        for suffix in ("_RGB.png", "_perfect_depth.tiff", "_mask.png"):
            image = cv2.imread(str(folder / f"{scene.scene_id}{suffix}"), cv2.IMREAD_UNCHANGED)
            assert image.shape[:2] == (1024, 1024), suffix
        # the crop is on the carrier: it holds (nearly) as many carrier pixels as the best square of its side could
        carrier = scene.instance_mask() == next(i["instance_id"] for i in scene.instances("carrier"))
        best = max(carrier[b : b + h, a : a + w].sum() for a in range(0, scene.width - w + 1, 4) for b in range(0, scene.height - h + 1, 4))
        assert carrier[y : y + h, x : x + w].sum() >= 0.95 * best


def test_labels_read_by_the_loader_lie_on_the_surface_they_were_annotated_on(exported):
    """Independent of the crop record: the loader's depth at each label's centre is the source depth there."""
    dataset, out, cfg = exported
    agree = total = 0
    for scene in dataset.scenes():
        folder = out / scene.scene_id
        depth, shape = ggcnn_depth(folder / f"{scene.scene_id}_perfect_depth.tiff")
        assert shape == (1024, 1024)
        read = [as_rect(c) for c in ggcnn_read(folder / f"{scene.scene_id}_grasps.txt")]
        crop = json.loads((folder / f"{scene.scene_id}_crop.json").read_text())
        source = [r for r in _positives(scene, cfg)]
        source_depth = scene.depth()
        kept = [
            r
            for r in source
            if crop["crop_px"][0] <= r.u < crop["crop_px"][0] + crop["crop_px"][2]
            and crop["crop_px"][1] <= r.v < crop["crop_px"][1] + crop["crop_px"][3]
        ]
        assert len(read) == len(kept) == crop["grasps_kept"]
        for r, s in zip(read, kept):
            total += 1
            agree += abs(depth_at(depth, r.u, r.v) - depth_at(source_depth, s.u, s.v)) < 0.005
    assert total > 20 and agree >= 0.9 * total, (agree, total)


def test_labels_fed_back_as_predictions_match_as_on_real_jacquard(exported):
    dataset, out, cfg = exported
    n = 0
    for scene in dataset.scenes():
        folder = out / scene.scene_id
        crop = json.loads((folder / f"{scene.scene_id}_crop.json").read_text())
        x, y, side, _ = crop["crop_px"]
        s = OUTPUT_SIZE / side  # source pixels -> the loader's output_size square, from the record
        truths = [Rect((r.u - x) * s, (r.v - y) * s, r.angle_rad, r.width_px * s, r.jaw_px * s) for r in _positives(scene, cfg)]
        for pred in (as_rect(c) for c in ggcnn_read(folder / f"{scene.scene_id}_grasps.txt")):
            assert matches(pred, truths)
            n += 1
    assert n > 20


def test_an_unsquared_view_would_be_read_distorted(exported):
    """The check above has teeth: the old export (the camera image as it is, rectangles unscaled) fails it."""
    dataset, _, cfg = exported
    agree = total = 0
    for scene in dataset.scenes():
        source_depth = scene.depth()
        resized = cv2.resize(source_depth, (OUTPUT_SIZE, OUTPUT_SIZE), interpolation=cv2.INTER_NEAREST)
        for r in _positives(scene, cfg):
            total += 1
            u, v = (r.u - 0.5) * OUTPUT_SIZE / 1024 + 0.5, (r.v - 0.5) * OUTPUT_SIZE / 1024 + 0.5
            agree += abs(depth_at(resized, u, v) - depth_at(source_depth, r.u, r.v)) < 0.005
    assert total > 20 and agree < 0.6 * total, (agree, total)
