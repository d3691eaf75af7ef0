"""Jacquard and Cornell: angle sign, corner order and the round trip through both formats."""

import math

import numpy as np
import pytest

from bingrasp.common.rects import Rect, parse_cornell_text, parse_jacquard_line, to_cornell_lines, to_jacquard_line, wrap_half_pi
from bingrasp.dataset.config import ExportConfig
from bingrasp.dataset.export import export
from bingrasp.dataset.reader import Dataset
from bingrasp.scene.synthetic import SyntheticConfig, make_dataset


def ggcnn_corners_from_jacquard(line):
    """GG-CNN's reading of a Jacquard line (Grasp(center=(y, x), angle=-theta).as_gr), as (x, y) corners."""
    x, y, theta, length, width = (float(v) for v in line.split(";"))
    a = -theta / 180.0 * np.pi
    xo, yo = np.cos(a), np.sin(a)
    y1, x1 = y + length / 2 * yo, x - length / 2 * xo
    y2, x2 = y - length / 2 * yo, x + length / 2 * xo
    pts_yx = [
        [y1 - width / 2 * xo, x1 - width / 2 * yo],
        [y2 - width / 2 * xo, x2 - width / 2 * yo],
        [y2 + width / 2 * xo, x2 + width / 2 * yo],
        [y1 + width / 2 * xo, x1 + width / 2 * yo],
    ]
    return np.array(pts_yx)[:, ::-1]


def ggcnn_angle_from_cornell(corners_xy):
    """GG-CNN's GraspRectangle.angle of Cornell corners (its anticlockwise convention)."""
    p = np.asarray(corners_xy)[:, ::-1]  # (y, x)
    dx, dy = p[1, 1] - p[0, 1], p[1, 0] - p[0, 0]
    return (np.arctan2(-dy, dx) + np.pi / 2) % np.pi - np.pi / 2


def random_rects(rng, n=200):
    angles = np.concatenate([rng.uniform(-np.pi / 2, np.pi / 2, n - 3), [np.pi / 2, 1e-9, -np.pi / 2 + 1e-6]])
    return [
        Rect(float(rng.uniform(0, 640)), float(rng.uniform(0, 480)), wrap_half_pi(a), float(rng.uniform(5, 120)), float(rng.uniform(2, 40)))
        for a in angles
    ]


def test_wrap_half_pi():
    assert wrap_half_pi(-math.pi / 2) == pytest.approx(math.pi / 2)
    assert wrap_half_pi(math.pi) == pytest.approx(0.0, abs=1e-12)
    assert wrap_half_pi(0.75 * math.pi) == pytest.approx(-0.25 * math.pi)


def test_known_answer_clockwise_on_screen():
    r = Rect(100.5, 50.5, math.radians(30), 40.0, 10.0)
    assert to_jacquard_line(r, 2) == "100.00;50.00;30.00;40.00;10.00"
    corners = np.array([[float(v) for v in ln.split()] for ln in to_cornell_lines(r, 6)])
    along = corners[1] - corners[0]
    assert np.hypot(*along) == pytest.approx(40.0) and np.hypot(*(corners[2] - corners[1])) == pytest.approx(10.0)
    assert along[0] > 0 and along[1] > 0  # +30 deg: to the right and down (v grows downwards)
    assert ggcnn_angle_from_cornell(corners) == pytest.approx(-math.radians(30))


def test_corner_round_trip():
    for r in random_rects(np.random.default_rng(1)):
        assert Rect.from_corners(r.corners()).close_to(r, tol_px=1e-9, tol_rad=1e-9)


def test_text_round_trips():
    for r in random_rects(np.random.default_rng(2)):
        assert parse_jacquard_line(to_jacquard_line(r, 6)).close_to(r, tol_px=1e-5, tol_rad=1e-6)
    rects = random_rects(np.random.default_rng(3))
    text = "".join(line + "\n" for r in rects for line in to_cornell_lines(r, 6))
    back = parse_cornell_text(text)
    assert len(back) == len(rects) and all(a.close_to(b, tol_px=1e-5, tol_rad=1e-5) for a, b in zip(back, rects))


def test_jacquard_and_cornell_agree_as_ggcnn_reads_them():
    """The same grasp written to both formats gives the same corners, in the same order, to GG-CNN's readers."""
    for r in random_rects(np.random.default_rng(4)):
        from_jacquard = ggcnn_corners_from_jacquard(to_jacquard_line(r, 6))
        from_cornell = np.array([[float(v) for v in ln.split()] for ln in to_cornell_lines(r, 6)])
        np.testing.assert_allclose(from_jacquard, from_cornell, atol=1e-4)


def test_cornell_skips_nan_groups():
    text = "1 1\n2 1\n2 2\n1 2\nNaN NaN\n3 3\n4 4\n5 5\n"
    assert len(parse_cornell_text(text)) == 1


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("grasps") / "ds", SyntheticConfig(scenes=3, width=128, height=96, seed=21))


def test_exports_round_trip_through_both_formats(dataset, tmp_path):
    cfg = ExportConfig(format="jacquard", decimals=5)
    jac = export(Dataset(dataset), tmp_path / "jac", cfg)
    cor = export(Dataset(dataset), tmp_path / "cor", ExportConfig(format="cornell", decimals=5))
    assert not jac["errors"] and not cor["errors"] and jac["grasps"] + jac["grasps_outside_crop"] == cor["positives"] > 0
    mapping = {}
    import json

    mapping = json.loads((tmp_path / "cor" / "bingrasp_scenes.json").read_text())
    assert mapping["pcd0100"] == "scene_000000"
    for k, scene in enumerate(Dataset(dataset).scenes()):
        grasps = scene.annotation["grasps"]
        pos = [Rect.from_annotation(g["rect"]) for g in grasps if g["reachable"] and g["quality"] >= cfg.positive_min_quality]
        neg = [Rect.from_annotation(g["rect"]) for g in grasps if not g["reachable"] or g["quality"] < cfg.negative_max_quality]
        lines = (tmp_path / "jac" / scene.scene_id / f"{scene.scene_id}_grasps.txt").read_text().splitlines()
        crop = json.loads((tmp_path / "jac" / scene.scene_id / f"{scene.scene_id}_crop.json").read_text())
        x, y, side, _ = crop["crop_px"]
        scale = crop["scale"]  # Jacquard views are square crops resized to 1024: back to source pixels
        from_jac = [
            Rect(r.u / scale + x, r.v / scale + y, r.angle_rad, r.width_px / scale, r.jaw_px / scale)
            for r in (parse_jacquard_line(ln) for ln in lines)
        ]
        in_crop = [x <= r.u < x + side and y <= r.v < y + side for r in pos]
        stem = f"pcd{100 + k:04d}"
        from_cpos = parse_cornell_text((tmp_path / "cor" / "01" / f"{stem}cpos.txt").read_text())
        from_cneg = parse_cornell_text((tmp_path / "cor" / "01" / f"{stem}cneg.txt").read_text())
        assert len(from_jac) == sum(in_crop) and len(from_cpos) == len(pos) and len(from_cneg) == len(neg)
        # the corners carry 5 decimals: the angle of a rectangle w pixels long is known to ~1e-5 / w rad
        for a, b in zip([r for r, keep in zip(pos, in_crop) if keep], from_jac):
            assert a.close_to(b, 1e-3 / scale + 1e-4, 1e-5)
        for a, c in zip(pos, from_cpos):
            assert a.close_to(c, 1e-4, max(1e-5, 1e-4 / a.width_px))
        for a, c in zip(neg, from_cneg):
            assert a.close_to(c, 1e-4, max(1e-5, 1e-4 / a.width_px))
        for suffix in ("_RGB.png", "_perfect_depth.tiff", "_mask.png"):
            assert (tmp_path / "jac" / scene.scene_id / f"{scene.scene_id}{suffix}").is_file()
        import cv2

        depth = cv2.imread(str(tmp_path / "cor" / "01" / f"{stem}d.tiff"), cv2.IMREAD_UNCHANGED)
        np.testing.assert_array_equal(depth, scene.depth())
        assert (tmp_path / "cor" / "01" / f"{stem}r.png").is_file()
