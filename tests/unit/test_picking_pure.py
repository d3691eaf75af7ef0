"""Picking benchmark pieces with known answers: pixel-to-grasp conversion, baselines, figures."""

import numpy as np
import pytest

from bingrasp.picking.figures import RoundResult, markdown_table, ratio_with_interval, summarise
from bingrasp.picking.grasps import PixelGrasp, pixel_depth, to_camera_grasp, to_pixel_grasp
from bingrasp.picking.planners import HighestPointPlanner, RandomForegroundPlanner, foreground_mask

K = np.array([[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]])


def box_scene():
    """A floor at 1.0 m with a 10 x 4 cm box top at 0.9 m, long side along u, centred at (400, 300)."""
    depth = np.full((480, 640), 1.0, dtype=np.float32)
    half_u, half_v = int(0.05 * 500 / 0.9), int(0.02 * 500 / 0.9)
    depth[300 - half_v : 300 + half_v, 400 - half_u : 400 + half_u] = 0.9
    return depth


def test_pixel_to_camera_grasp_known_answer():
    depth = np.full((480, 640), 0.8, dtype=np.float32)
    g = to_camera_grasp(PixelGrasp(u=420.0, v=240.0, angle_rad=np.pi / 2, width_px=50.0), depth, K, grasp_below_surface_m=0.02)
    np.testing.assert_allclose(g.T_cam_grasp[:3, 3], [100 * 0.82 / 500, 0.0, 0.82])
    np.testing.assert_allclose(g.T_cam_grasp[:3, 2], [0, 0, 1])  # approach along the optical axis
    np.testing.assert_allclose(g.T_cam_grasp[:3, 1], [0, 1, 0], atol=1e-12)  # closing axis along +v
    assert np.linalg.det(g.T_cam_grasp[:3, :3]) == pytest.approx(1.0)
    assert g.width_m == pytest.approx(50 * 0.8 / 500)
    assert g.surface_depth_m == pytest.approx(0.8)


K_TALL = np.array([[500.0, 0.0, 320.0], [0.0, 250.0, 240.0], [0.0, 0.0, 1.0]])  # pixels twice as tall as wide


def test_non_square_pixels_known_answer():
    # 40 px along the image diagonal: 40 cos45 / 500 m across and 40 sin45 / 250 m down at 1 m depth
    depth = np.full((480, 640), 1.0, dtype=np.float32)
    g = to_camera_grasp(PixelGrasp(u=320.0, v=240.0, angle_rad=np.pi / 4, width_px=40.0), depth, K_TALL, grasp_below_surface_m=0.0)
    step = np.array([40 * np.cos(np.pi / 4) / 500, 40 * np.sin(np.pi / 4) / 250])
    assert g.width_m == pytest.approx(np.linalg.norm(step))
    np.testing.assert_allclose(g.T_cam_grasp[:2, 1], step / np.linalg.norm(step))  # the closing axis points where the pixels do


@pytest.mark.parametrize("camera", [K, K_TALL], ids=["square pixels", "tall pixels"])
@pytest.mark.parametrize("angle", [-1.2, -0.3, 0.0, 0.7, np.pi / 2])
def test_conversion_round_trip(angle, camera):
    depth = np.full((480, 640), 0.7, dtype=np.float32)
    g = PixelGrasp(u=100.5, v=380.5, angle_rad=angle, width_px=40.0)
    back = to_pixel_grasp(*(lambda c: (c.T_cam_grasp, c.width_m))(to_camera_grasp(g, depth, camera, grasp_below_surface_m=0.0)), camera)
    assert back.u == pytest.approx(g.u) and back.v == pytest.approx(g.v)
    assert back.angle_rad == pytest.approx(angle)
    assert back.width_px == pytest.approx(40.0)


def test_network_and_benchmark_agree_on_the_opening():
    from bingrasp.common.camera import Intrinsics
    from bingrasp.model.predict import grasp_in_camera

    depth = np.full((480, 640), 0.9, dtype=np.float32)
    for angle in (0.0, 0.5, np.pi / 2):
        bench = to_camera_grasp(PixelGrasp(u=300.0, v=200.0, angle_rad=angle, width_px=30.0), depth, K_TALL, grasp_below_surface_m=0.0)
        net = grasp_in_camera((300.0, 200.0, angle, 30.0, 10.0), depth, Intrinsics.from_K(K_TALL))
        assert net["width_m"] == pytest.approx(bench.width_m)
        np.testing.assert_allclose(net["T_cam_grasp"], bench.T_cam_grasp)
        # the finger size lies across the closing axis
        assert net["jaw_m"] == pytest.approx(10.0 * 0.9 * np.hypot(np.sin(angle) / 500, np.cos(angle) / 250))


def test_pixel_depth_ignores_holes():
    depth = np.full((10, 10), 0.5)
    depth[5, 5] = 0.0
    depth[4, 4] = np.nan
    assert pixel_depth(depth, 5.2, 5.7) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="no valid depth"):
        pixel_depth(np.zeros((10, 10)), 5, 5)


def test_foreground_and_highest_point():
    depth = box_scene()
    mask = foreground_mask(depth)
    assert mask[300, 400] and not mask[50, 50]
    (g,) = HighestPointPlanner()(depth, K, np.random.default_rng(0))
    assert abs(g.u - 400) < 60 and abs(g.v - 300) < 25
    # the box is long along u: the jaw closes across it, along v
    assert abs(abs(g.angle_rad) - np.pi / 2) < 0.2
    assert g.width_px == pytest.approx(0.07 * 500 / 0.9)


def test_random_planner_stays_on_the_foreground():
    depth = box_scene()
    grasps = RandomForegroundPlanner(proposals=20)(depth, K, np.random.default_rng(1))
    assert len(grasps) == 20
    assert all(depth[int(g.v), int(g.u)] == pytest.approx(0.9) for g in grasps)
    again = RandomForegroundPlanner(proposals=20)(depth, K, np.random.default_rng(1))
    assert [(g.u, g.v, g.angle_rad) for g in grasps] == [(g.u, g.v, g.angle_rad) for g in again]
    assert RandomForegroundPlanner()(np.full((20, 20), 1.0), K, np.random.default_rng(0)) == []


def test_figures_and_table():
    rng = np.random.default_rng(0)
    fig = ratio_with_interval([8, 9, 7], [10, 10, 10], rng)
    assert fig.value == pytest.approx(80.0) and fig.low <= 80.0 <= fig.high
    rounds = [RoundResult(placed=5, attempts=6, successes=4, removed=4), RoundResult(placed=5, attempts=5, successes=5, removed=5)]
    s = summarise(rounds, rng)
    assert s["success"].value == pytest.approx(100 * 9 / 11) and s["cleared"].value == pytest.approx(90.0)
    table = markdown_table({("ggcnn", "pile"): s})
    assert "| ggcnn | pile | 81.8" in table and "VGN (GIGA paper) | packed | 74.5" in table


def test_paired_difference_known_answers():
    from bingrasp.picking.figures import baseline_pairs, paired_difference

    rng = np.random.default_rng(0)
    clean = [RoundResult(placed=5, attempts=5, successes=5, removed=5) for _ in range(10)]
    half = [RoundResult(placed=5, attempts=4, successes=2, removed=2) for _ in range(10)]
    d = paired_difference(clean, half, rng)
    assert d["success"].value == pytest.approx(50.0) and d["success"].low == pytest.approx(50.0) == d["success"].high
    assert d["cleared"].value == pytest.approx(60.0)
    same = paired_difference(half, half, rng)
    assert same["success"].value == 0.0 and same["success"].low == 0.0 == same["success"].high
    # a lead on some scenes and a loss on others: the interval straddles zero
    mixed = [RoundResult(5, 5, 5, 5) if i % 2 else RoundResult(5, 5, 1, 1) for i in range(20)]
    steady = [RoundResult(5, 5, 3, 3) for _ in range(20)]
    m = paired_difference(mixed, steady, rng)
    assert m["success"].low < 0 < m["success"].high
    with pytest.raises(ValueError, match="same scenes"):
        paired_difference(clean, [RoundResult(4, 4, 4, 4)] * 10, rng)
    with pytest.raises(ValueError, match="must match"):
        paired_difference(clean, clean[:3], rng)
    assert baseline_pairs(["ggcnn+clearance", "random", "highest", "ggcnn", "highest+clearance"]) == [
        ("ggcnn+clearance", "highest+clearance"),
        ("ggcnn", "random"),
        ("ggcnn", "highest"),
    ]


def test_results_keep_rounds_and_compare_in_pairs(tmp_path):
    import json

    from bingrasp.picking.figures import paired_table
    from bingrasp.picking.report import write_results

    rng = np.random.default_rng(0)
    net = [RoundResult(5, 5, 5, 5), RoundResult(5, 6, 4, 4), RoundResult(5, 5, 5, 5)]
    base = [RoundResult(5, 7, 3, 3), RoundResult(5, 6, 3, 3), RoundResult(5, 5, 4, 4)]
    results = {("ggcnn", "pile"): summarise(net, rng), ("highest", "pile"): summarise(base, rng)}
    write_results(tmp_path, results, {"seed": 0}, paired_table(results, rng))
    rows = {r["planner"]: r for r in json.loads((tmp_path / "results.json").read_text())["results"]}
    assert rows["ggcnn"]["per_round"] == [[5, 5, 5, 5], [5, 6, 4, 4], [5, 5, 5, 5]]
    text = (tmp_path / "results.md").read_text()
    # 14/16 against 10/18 attempts, 14/15 against 10/15 objects
    assert "| ggcnn | highest | pile | +31.9 (" in text and "| +26.7 (" in text


def test_written_rounds_read_back_as_they_were(tmp_path):
    from bingrasp.picking.report import read_rounds, write_results

    rounds = {("ggcnn", "pile"): [RoundResult(5, 6, 4, 4), RoundResult(5, 2, 0, 0)], ("highest", "packed"): [RoundResult(4, 4, 3, 3)]}
    rng = np.random.default_rng(0)
    write_results(tmp_path, {k: summarise(v, rng) for k, v in rounds.items()}, {"seed": 3, "rounds": 2})
    meta, back = read_rounds(tmp_path / "results.json")
    assert meta == {"seed": 3, "rounds": 2} and back == rounds


def test_rounds_without_attempts_write_valid_json(tmp_path):
    import json

    from bingrasp.picking.report import write_results

    s = summarise([RoundResult(placed=4, attempts=0, successes=0, removed=0)], np.random.default_rng(0))
    write_results(tmp_path, {("ggcnn", "pile"): s}, {"seed": 0})
    rows = json.loads((tmp_path / "results.json").read_text())["results"]
    assert rows[0]["success_pct"] is None and rows[0]["cleared_pct"] == 0.0
    assert "| ggcnn | pile | no attempts |" in (tmp_path / "results.md").read_text()


def test_highest_point_proposes_each_surface_highest_first():
    depth = box_scene()  # box top at 0.9 m around (400, 300)
    depth[100:140, 100:120] = 0.85  # a higher, 40 x 20 px block: closing across its 20 px (along u)
    grasps = HighestPointPlanner()(depth, K, np.random.default_rng(0))
    assert len(grasps) == 2
    first, second = grasps
    assert 100 <= first.u <= 120 and 100 <= first.v <= 140 and abs(first.angle_rad) < 1e-6
    assert 380 <= second.u <= 420 and 290 <= second.v <= 310 and abs(abs(second.angle_rad) - np.pi / 2) < 1e-6
    assert first.quality > second.quality
    assert len(HighestPointPlanner(proposals=1)(depth, K, np.random.default_rng(0))) == 1


def test_picking_config_refuses_an_unknown_sensor_model():
    """A Python caller's bad sensor name fails where it is given, with the known names, not at the first render."""
    from bingrasp.sim.picking.records import PickingConfig

    assert PickingConfig(sensor="kinect_v1").sensor == "kinect_v1" and PickingConfig().sensor == ""
    with pytest.raises(ValueError, match=r"'kinect_v9'.*realsense_d435.*exact depth"):
        PickingConfig(sensor="kinect_v9")
