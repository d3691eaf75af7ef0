"""Bias statistics, warnings, pictures and the command line."""

import json
import shutil

import cv2
import numpy as np
import pytest

from bingrasp.common import dataset_index
from bingrasp.common import mesh_io as meshio
from bingrasp.dataset.cli import main
from bingrasp.dataset.config import PicturesConfig, StatsConfig
from bingrasp.dataset.pictures import draw_grasps, quality_color, write_pictures
from bingrasp.dataset.reader import Dataset
from bingrasp.dataset.stats import collect, shape_class, warnings_for, write_report
from bingrasp.scene.synthetic import SyntheticConfig, make_dataset


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("rep") / "ds", SyntheticConfig(scenes=4, width=128, height=96, seed=13))


def test_collect_counts_match_annotations(root):
    s = collect(Dataset(root), StatsConfig())
    anns = [sc.annotation for sc in Dataset(root).scenes()]
    assert s["n_scenes"] == 4
    assert s["n_grasps"] == sum(len(a["grasps"]) for a in anns)
    assert s["n_reachable"] == sum(g["reachable"] for a in anns for g in a["grasps"])
    assert sorted(s["objects_per_scene"]) == sorted(sum(i["category"] == "object" for i in a["instances"]) for a in anns)
    assert 0.0 <= s["camera_tilt_deg"].min() and s["camera_tilt_deg"].max() <= 20.0 + 1e-6
    assert s["parallel_reachable"] == s["geometry_known_reachable"] == s["n_reachable"]  # boxes: every grasp on parallel faces


def test_boxes_warn_about_parallel_faces_and_one_shape(root):
    out = write_report(Dataset(root), root / "report", StatsConfig())
    assert any("parallel faces" in w for w in out["warnings"])
    assert any("shape class 'box'" in w for w in out["warnings"])
    text = (root / "report" / "report.md").read_text()
    assert "## Bias warnings" in text and "camera.png" in text and "contact sheet" in text.lower()
    for plot in out["plots"]:
        assert cv2.imread(plot) is not None
    stats = json.loads((root / "report" / "stats.json").read_text())
    assert stats["n_scenes"] == 4 and stats["warnings"] == out["warnings"]


def test_one_object_dominating_is_warned(root, tmp_path):
    copy_dir = tmp_path / "ds"
    shutil.copytree(root, copy_dir)
    for ann_path in (copy_dir / "scenes").glob("*/annotation.json"):
        doc = json.loads(ann_path.read_text())
        for g in doc["grasps"]:
            if g["object_id"] != "box_small":
                g.update(reachable=False, reason="blocked_by_object")
        ann_path.write_text(json.dumps(doc))
    dataset_index.rebuild_index(copy_dir)
    warnings = write_report(Dataset(copy_dir), copy_dir / "report", StatsConfig())["warnings"]
    assert any("object 'box_small' holds 100%" in w for w in warnings)
    assert any("'box_long'" in w and "never has a reachable grasp" in w for w in warnings)


def test_stale_index_is_rebuilt(root, tmp_path):
    copy_dir = tmp_path / "ds"
    shutil.copytree(root, copy_dir)
    (copy_dir / "index.sqlite").unlink()
    assert collect(Dataset(copy_dir), StatsConfig())["n_scenes"] == 4
    shutil.rmtree(copy_dir / "scenes" / "scene_000003")
    assert collect(Dataset(copy_dir), StatsConfig())["n_scenes"] == 3


def test_fill_table_and_sparse_bins_warning(root, tmp_path):
    anns = [sc.annotation for sc in Dataset(root).scenes()]
    s = collect(Dataset(root), StatsConfig())
    assert sorted(s["fill_volume_fraction"]) == pytest.approx(sorted(a["fill"]["volume_fraction"] for a in anns))
    assert len(s["fill_target_volume_fraction"]) == 0  # no target drawn: left out of the table
    out = write_report(Dataset(root), tmp_path / "report", StatsConfig())
    text = (tmp_path / "report" / "report.md").read_text()
    assert "## Fill" in text and "| objects' volume / inner volume | 4 |" in text and "target volume" not in text
    assert "<h2>Fill</h2>" in (tmp_path / "report" / "report.html").read_text()
    sparse = max(a["fill"]["volume_fraction"] for a in anns) < 0.1
    assert any("bins are sparse" in w for w in out["warnings"]) == sparse
    copy_dir = tmp_path / "ds"
    shutil.copytree(root, copy_dir)
    for k, ann_path in enumerate(sorted((copy_dir / "scenes").glob("*/annotation.json"))):
        doc = json.loads(ann_path.read_text())
        if k == 0:
            del doc["fill"]  # an older annotation: NULL in the index, left out of the table
        else:
            doc["fill"]["volume_fraction"] = 0.01 * k
        ann_path.write_text(json.dumps(doc))
    dataset_index.rebuild_index(copy_dir)
    out = write_report(Dataset(copy_dir), copy_dir / "report", StatsConfig())
    warning = next(w for w in out["warnings"] if "bins are sparse" in w)
    assert "at most 3.0%" in warning and "over 3 scenes" in warning and "fill_fraction" in warning
    assert "| objects' volume / inner volume | 3 | 0.010 | 0.020 | 0.030 |" in (copy_dir / "report" / "report.md").read_text()
    assert not any(
        "bins are sparse" in w for w in write_report(Dataset(copy_dir), copy_dir / "r2", StatsConfig(sparse_fill=0.02))["warnings"]
    )


def test_low_diversity_warnings():
    s = {
        "reachable_per_object": {},
        "instances_per_object": {},
        "n_grasps": 0,
        "n_reachable": 0,
        "reasons": {},
        "camera_tilt_deg": np.array([10.0, 10.5, 11.0]),
        "camera_distance_m": np.array([0.6, 0.61]),
        "light_power_w": np.array([100.0, 100.0]),
        "light_colors": np.ones((3, 3)),
        "carrier_kinds": {"klt": 3},
        "packaging_kinds": {},
        "n_scenes": 3,
    }
    from collections import Counter

    s["reachable_per_object"], s["instances_per_object"], s["reasons"] = Counter(), Counter(), Counter()
    w = " | ".join(warnings_for(s, StatsConfig()))
    for needle in (
        "no reachable grasps",
        "camera tilt spans only",
        "camera distance",
        "light power",
        "same colour",
        "one carrier kind",
        "no packaging",
    ):
        assert needle in w, needle


def test_shape_classes():
    def obj(ext, vol):
        return {"mesh": {"extents_m": ext, "volume_m3": vol}}

    assert shape_class(obj([1, 1, 1], 1.0)) == "box-like"
    assert shape_class(obj([1, 1, 1], np.pi / 4)) == "cylinder-like"
    assert shape_class(obj([1, 1, 1], np.pi / 6)) == "rounded"
    assert shape_class({"mesh": {"shape": "ring"}}) == "ring"


def test_quality_colours_and_drawing():
    assert quality_color(0.0) == (40, 0, 235) and quality_color(1.0) == (40, 215, 0)
    img = np.zeros((100, 100, 3), np.uint8)
    rect = {"center_px": [50.5, 50.5], "angle_rad": 0.0, "width_px": 40.0, "jaw_px": 10.0}
    solid = draw_grasps(img, [{"rect": rect, "quality": 1.0, "reachable": True}], 1, PicturesConfig())
    faint = draw_grasps(img, [{"rect": rect, "quality": 1.0, "reachable": False, "reason": "blocked_by_wall"}], 1, PicturesConfig())
    # the finger edge (jaw) of the rectangle runs vertically at u = 70.5 (index column 70)
    assert tuple(solid[50, 70]) == quality_color(1.0)
    assert 0 < faint[45, 70, 1] < 0.6 * quality_color(1.0)[1]
    hidden = draw_grasps(
        img, [{"rect": rect, "quality": 1.0, "reachable": False, "reason": "blocked_by_wall"}], 1, PicturesConfig(show_rejected=False)
    )
    assert not hidden.any()


def test_pictures_and_contact_sheet(root, tmp_path):
    cfg = PicturesConfig(sheet_columns=3, thumb_width=100)
    result = write_pictures(Dataset(root), tmp_path / "pics", cfg)
    assert result["scenes"] == 4 and not result["errors"]
    for name in ("rgb_grasps", "depth_grasps", "instances", "classes", "panel"):
        assert (tmp_path / "pics" / "scene_000000" / f"{name}.png").is_file()
    sheet = cv2.imread(result["contact_sheet"])
    assert sheet.shape[1] == 3 * 100
    panel = cv2.imread(str(tmp_path / "pics" / "scene_000000" / "panel.png"))
    assert panel.shape[1] == 2 * 640  # 128 px images drawn 5x


def test_cli_commands(root, tmp_path, capsys):
    ds = str(root)
    for fmt in ("coco", "bop", "jacquard", "cornell"):
        assert main(["export", ds, "--format", fmt, str(tmp_path / fmt)]) == 0
    assert main(["index", ds]) == 0
    assert main(["check", ds]) == 0
    assert main(["report", ds, "--out", str(tmp_path / "report"), "--sheet-scenes", "2"]) == 0
    out = capsys.readouterr().out
    assert "report:" in out and "contact sheet:" in out and (tmp_path / "report" / "pictures" / "contact_sheet.png").is_file()
    (tmp_path / "bad.toml").write_text("[export]\nno_such_option = 1\n")
    assert main(["export", ds, "--config", str(tmp_path / "bad.toml"), str(tmp_path / "x")]) == 1
    assert "no_such_option" in capsys.readouterr().err
    assert main(["export", str(tmp_path / "nowhere"), str(tmp_path / "y")]) == 1
    capsys.readouterr()
    assert main(["export", ds, "--format", "yolo", str(tmp_path / "z")]) == 1
    assert "command line: [export] format: 'yolo' is not one of 'coco'" in capsys.readouterr().err
    assert not (tmp_path / "z").exists()


def test_bad_scene_is_reported_and_the_rest_exported(root, tmp_path, capsys):
    copy_dir = tmp_path / "ds"
    shutil.copytree(root, copy_dir)
    (copy_dir / "scenes" / "scene_000001" / "instances.png").unlink()
    assert main(["export", str(copy_dir), "--format", "coco", str(tmp_path / "coco")]) == 2
    assert "scene_000001" in capsys.readouterr().err
    doc = json.loads((tmp_path / "coco" / "annotations.json").read_text())
    assert len(doc["images"]) == 3


def test_mesh_round_trips(tmp_path):
    box = meshio.Mesh(
        np.array([[x, y, z] for x in (0, 1.0) for y in (0, 2.0) for z in (0, 3.0)]),
        np.array(
            [
                [0, 1, 3],
                [0, 3, 2],
                [4, 6, 7],
                [4, 7, 5],
                [0, 4, 5],
                [0, 5, 1],
                [2, 3, 7],
                [2, 7, 6],
                [0, 2, 6],
                [0, 6, 4],
                [1, 5, 7],
                [1, 7, 3],
            ]
        ),
    )
    (tmp_path / "b.ply").write_bytes(meshio.ply_bytes(box))
    back = meshio.load_mesh(tmp_path / "b.ply")
    np.testing.assert_allclose(back.vertices, box.vertices)
    np.testing.assert_array_equal(back.faces, box.faces)
    assert box.volume() == pytest.approx(6.0) and meshio.diameter(box.vertices) == pytest.approx(np.sqrt(14))
    tri = box.vertices[box.faces].astype("<f4")
    rec = np.zeros(len(tri), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = tri
    (tmp_path / "b.stl").write_bytes(b"\0" * 80 + np.uint32(len(tri)).tobytes() + rec.tobytes())
    stl = meshio.load_mesh(tmp_path / "b.stl")
    assert len(stl.vertices) == 8 and stl.volume() == pytest.approx(6.0)
    rng = np.random.default_rng(0)
    cloud = rng.normal(size=(5000, 3))
    cloud /= np.linalg.norm(cloud, axis=1, keepdims=True)
    assert meshio.diameter(cloud) == pytest.approx(2.0, abs=2e-3)
    with pytest.raises(meshio.MeshError, match="b.xyz"):
        meshio.load_mesh(tmp_path / "b.xyz")
