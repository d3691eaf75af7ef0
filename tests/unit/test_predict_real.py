"""Inference on a real depth image (model/predict.py, model/depth_io.py): layouts, refusals, pixel density, masks, camera frame."""

import json

import numpy as np
import pytest

from bingrasp.common.camera import Intrinsics
from bingrasp.model.depth_io import DepthError, check_plausible, read_depth, write_depth_png
from bingrasp.model.postprocess import PostprocessConfig
from bingrasp.model.predict import density_scale, parse_workspace, predict_image

TRAIN_PPM = 400.0  # training images: 400 px per metre at their working distance
META = {
    "network": "ggcnn",
    "normalisation": {"mode": "median", "offset_m": 0.0},
    "width_scale_px": 150.0,
    "input_scale": 1.0,
    "pixel_density": {"focal_px": 440.0, "working_distance_m": 1.1, "px_per_m": TRAIN_PPM},
}
POST = PostprocessConfig(min_distance=10, threshold=0.1, top_k=5, jaw_ratio=0.5)
K = Intrinsics(520.0, 520.0, 320.0, 240.0, 640, 480)


def _scene(h=480, w=640, z=0.8):
    d = np.full((h, w), z, np.float32)
    d[200:280, 280:360] = z - 0.05  # an object
    return d


class PeakPredictor:
    """Heads with one quality peak at network pixel ``at`` (col, row) as a fraction of the input size; records the input shape."""

    def __init__(self, at=(0.5, 0.5), q=0.9, width=0.2, extra=()):
        self.at, self.q, self.width, self.extra, self.shapes = at, q, width, extra, []

    def __call__(self, x):
        x = np.asarray(x)
        h, w = x.shape[-2:]
        self.shapes.append((h, w))
        yy, xx = np.mgrid[0:h, 0:w]
        heads = np.zeros((1, 4, h, w), np.float32)
        for (fx, fy), q in ((self.at, self.q), *self.extra):
            heads[0, 0] += q * np.exp(-((xx - fx * w) ** 2 + (yy - fy * h) ** 2) / (2 * 6.0**2))
        heads[0, 1] = 1.0  # cos 2a = 1: angle 0
        heads[0, 3] = self.width
        return heads


def test_depth_layouts(tmp_path):
    d = _scene(24, 32)
    np.save(tmp_path / "hw.npy", d)
    np.save(tmp_path / "hw1.npy", d[..., None])
    np.save(tmp_path / "1hw.npy", d[None])
    np.save(tmp_path / "mm_u16.npy", np.round(d * 1000).astype(np.uint16))
    np.save(tmp_path / "mm_i32.npy", np.round(d * 1000).astype(np.int32)[..., None])
    write_depth_png(tmp_path / "mm.png", d)
    for name in ("hw.npy", "hw1.npy", "1hw.npy"):
        np.testing.assert_array_equal(read_depth(tmp_path / name), d)
    for name in ("mm_u16.npy", "mm_i32.npy", "mm.png"):  # integers are millimetres, never metres
        np.testing.assert_allclose(read_depth(tmp_path / name), d, atol=6e-4)
    np.save(tmp_path / "rgb.npy", np.zeros((4, 4, 3), np.float32))
    with pytest.raises(DepthError, match=r"rgb.npy.*\(H, W\) or \(H, W, 1\)"):
        read_depth(tmp_path / "rgb.npy")


@pytest.mark.parametrize(
    "name,make,match",
    [
        ("zeros.npy", lambda p: np.save(p, np.zeros((8, 8), np.float32)), "no depth reading"),
        ("nan.npy", lambda p: np.save(p, np.full((8, 8), np.nan, np.float32)), "every pixel is NaN"),
        ("huge.npy", lambda p: np.save(p, np.full((8, 8), 1e6, np.float32)), "outside any sensor's range"),
        ("floatmm.npy", lambda p: np.save(p, np.full((8, 8), 730.0, np.float32)), "millimetres stored as float"),
        ("empty.npy", lambda p: p.write_bytes(b""), "empty"),
        ("junk.npy", lambda p: p.write_bytes(b"\x93NUMPY junk"), "not a plain numpy array"),
    ],
)
def test_implausible_depth_is_refused_naming_the_file_and_the_fix(tmp_path, name, make, match):
    path = tmp_path / name
    make(path)
    with pytest.raises(DepthError, match=match) as err:
        check_plausible(read_depth(path), path)
    assert str(path) in str(err.value)


def test_implausible_pixels_become_invalid_but_the_image_is_kept():
    d = _scene(20, 20)
    d[0, 0] = 1e6
    out = check_plausible(d, "x.npy")
    assert out[0, 0] == 0 and out[5, 5] == d[5, 5]


def test_image_is_brought_to_the_training_pixel_density_and_grasps_map_back():
    depth = _scene()  # 520 px / 0.8 m = 650 px/m: must shrink to 400 px/m
    pred = PeakPredictor(at=(0.5, 0.5))
    res = predict_image(pred, depth, META, POST, K)
    s = TRAIN_PPM * 0.8 / 520.0
    assert pred.shapes[0] == (round(480 * s), round(640 * s))
    assert res["scale"][0] == pytest.approx(s, rel=0.01)
    g = res["grasps"][0]
    assert g["center_px"][0] == pytest.approx(320, abs=1.5 / s) and g["center_px"][1] == pytest.approx(240, abs=1.5 / s)
    assert g["width_px"] == pytest.approx(0.2 * 150 / s, rel=0.05)  # 30 network px are 30 / s image px
    assert "training pixel density" in res["notes"][0]
    # the camera frame: the back-projected centre at the surface depth
    x = (g["center_px"][0] - K.cx) * g["surface_depth_m"] / K.fx
    assert g["position_m"][0] == pytest.approx(x, abs=1e-6) and g["position_m"][2] == pytest.approx(0.75, abs=1e-3)
    assert g["width_m"] == pytest.approx(g["width_px"] * 0.75 / K.fx, rel=1e-3)
    # a camera with the training density at its working distance (the median depth, the table) is not resized
    same = PeakPredictor()
    predict_image(same, _scene(z=1.3), META, POST, Intrinsics(400 * 1.3, 400 * 1.3, 320, 240, 640, 480))
    assert same.shapes[0] == (480, 640)


def test_no_intrinsics_runs_as_it_comes_and_says_what_is_limited():
    pred = PeakPredictor()
    res = predict_image(pred, _scene(), META, POST, None)
    assert pred.shapes[0] == (480, 640) and res["scale"] == (1.0, 1.0)
    assert "no intrinsics" in res["notes"][0] and "camera-frame" in res["notes"][0]
    assert res["grasps"] and "position_m" not in res["grasps"][0]
    old = {k: v for k, v in META.items() if k != "pixel_density"}
    assert "no pixel_density" in density_scale(old, _scene(), K)[2][0]


def test_never_a_grasp_on_an_invalid_pixel_or_outside_the_workspace(tmp_path):
    depth = _scene()
    depth[220:260, 300:340] = 0  # a hole right under the best peak
    pred = PeakPredictor(at=(0.5, 0.5), q=0.95, extra=[((0.2, 0.2), 0.5), ((0.8, 0.8), 0.4)])
    res = predict_image(pred, depth, META, POST, K)
    assert res["grasps"]
    for g in res["grasps"]:
        u, v = (int(c) for c in g["center_px"])
        assert depth[v, u] > 0
    assert (res["quality"][depth == 0] == 0).all()
    box = parse_workspace("400,300,640,480", depth.shape)
    res = predict_image(pred, depth, META, POST, K, workspace=box)
    assert res["grasps"]
    for g in res["grasps"]:
        assert g["center_px"][0] >= 400 and g["center_px"][1] >= 300
    import cv2

    mask = np.zeros(depth.shape, np.uint8)
    mask[:200, :300] = 255
    cv2.imwrite(str(tmp_path / "ws.png"), mask)
    res = predict_image(pred, depth, META, POST, K, workspace=parse_workspace(str(tmp_path / "ws.png"), depth.shape))
    assert res["grasps"] and all(g["center_px"][0] < 300 and g["center_px"][1] < 200 for g in res["grasps"])
    with pytest.raises(ValueError, match="x0,y0,x1,y1"):
        parse_workspace("1,2,3", depth.shape)
    with pytest.raises(ValueError, match="no pixel"):
        parse_workspace("700,0,800,10", depth.shape)


def test_qualities_stay_in_0_1():
    res = predict_image(PeakPredictor(q=7.0), _scene(), META, POST, K)
    assert res["grasps"] and all(0 <= g["quality"] <= 1 for g in res["grasps"])
    assert 0 <= res["quality"].min() and res["quality"].max() <= 1


def test_intrinsics_of_another_image_size_are_refused():
    with pytest.raises(ValueError, match="intrinsics are for 640x480"):
        predict_image(PeakPredictor(), _scene(240, 320), META, POST, K)
    with pytest.raises(ValueError, match="check the intrinsics"):
        predict_image(PeakPredictor(), _scene(), META, POST, Intrinsics(52000.0, 52000.0, 320, 240, 640, 480))


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    import torch

    from bingrasp.model.checkpoint import save_model
    from bingrasp.model.networks import build

    torch.manual_seed(0)
    folder = tmp_path_factory.mktemp("model")
    save_model(folder, build("ggcnn"), {**META, "postprocess": {"threshold": 0.0, "min_distance": 10}})
    return folder


def test_cli_predicts_and_refuses_with_exit_codes(tmp_path, model_dir, capsys):
    from bingrasp.model.cli import main

    np.save(tmp_path / "real.npy", _scene()[..., None])  # (H, W, 1) float metres, as the gqcnn files
    (tmp_path / "K.json").write_text(json.dumps({"K": K.K.tolist(), "width": 640, "height": 480}))
    out = tmp_path / "out"
    rc = main(
        [
            "predict",
            str(tmp_path / "real.npy"),
            "--model",
            str(model_dir),
            "--intrinsics",
            str(tmp_path / "K.json"),
            "--workspace",
            "100,100,540,380",
            "--out",
            str(out),
            "--no-progress",
            "--threads",
            "1",
        ]
    )
    assert rc == 0
    doc = json.loads((out / "real.grasps.json").read_text())
    assert doc["scale"][0] == pytest.approx(TRAIN_PPM * 0.8 / 520, rel=0.01)
    for g in doc["grasps"]:
        assert 100 <= g["center_px"][0] < 540 and 100 <= g["center_px"][1] < 380 and 0 <= g["quality"] <= 1 and "position_m" in g
    assert (out / "real.overlay.png").is_file()
    rc = main(["predict", str(tmp_path / "real.npy"), "--model", str(model_dir), "--out", str(out), "--no-progress", "--threads", "1"])
    assert rc == 0 and "no intrinsics" in capsys.readouterr().out
    np.save(tmp_path / "mm.npy", np.round(_scene() * 1000).astype(np.uint16))
    rc = main(["predict", str(tmp_path / "mm.npy"), "--model", str(model_dir), "--out", str(out), "--no-progress", "--threads", "1"])
    assert rc == 0 and "integer depth read as millimetres" in capsys.readouterr().out
    np.save(tmp_path / "zeros.npy", np.zeros((480, 640), np.float32))
    (tmp_path / "empty.npy").write_bytes(b"")
    for bad in ("zeros.npy", "empty.npy"):
        rc = main(["predict", str(tmp_path / bad), "--model", str(model_dir), "--out", str(out), "--no-progress", "--threads", "1"])
        err = capsys.readouterr().err
        assert rc != 0 and str(tmp_path / bad) in err and "Traceback" not in err


def test_realdepth_benchmark_runs_on_a_folder(tmp_path, model_dir, capsys):
    """benchmarks/bench_realdepth.py on a two-image folder in the gqcnn layout: counts, contact sheet, classes."""
    import importlib.util
    from pathlib import Path

    import cv2

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_realdepth.py"
    spec = importlib.util.spec_from_file_location("bench_realdepth", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    for i in range(2):
        np.save(tmp_path / f"depth_{i}.npy", _scene()[..., None])
        mask = np.zeros((480, 640), np.uint8)
        mask[200:280, 280:360] = 255
        cv2.imwrite(str(tmp_path / f"segmask_{i}.png"), mask)
    (tmp_path / "intrinsics.json").write_text(
        json.dumps({"fx": K.fx, "fy": K.fy, "cx": K.cx, "cy": K.cy, "width": 640, "height": 480, "K": K.K.tolist()})
    )
    assert bench.main(["--images", str(tmp_path), "--model", str(model_dir), "--threads", "1", "--sheet", str(tmp_path / "sheet.png")]) == 0
    out = capsys.readouterr().out
    assert "top-1 on object:" in out and "of 2;" in out and "of 10;" in out and "ISA" in out
    assert cv2.imread(str(tmp_path / "sheet.png")).shape[1] == 5 * 320
    depth, mask = _scene(), np.zeros((480, 640), bool)
    mask[200:280, 280:360] = True
    assert bench.classify(300, 240, depth, mask, 10, 7, 0.02) == "object"
    assert bench.classify(3, 240, depth, mask, 10, 7, 0.02) == "border"
    assert bench.classify(278.5, 240, depth, mask, 10, 7, 0.02) == "edge"  # beside the object's 5 cm step
    assert bench.classify(100, 100, depth, mask, 10, 7, 0.02) == "background"


def test_the_hand_check_drops_a_grasp_on_a_slab_the_hand_cannot_reach_around():
    """A strong peak on a large near slab cut by the image border (a robot link in view), a weaker one on a small box:
    alone the slab wins; with the hand check only the box's grasp is left, with where the hand goes."""
    from bingrasp.scene.hand_room import HandShape, TopDownExecution

    depth = np.full((480, 640), 0.8, np.float32)
    depth[226:254, 306:334] = 0.75  # a 4 x 4 cm box, 5 cm high, in the middle
    depth[:, 450:] = 0.5  # the slab: 30 cm above the floor, from x = 450 px to the right border
    pred = PeakPredictor(at=(0.5, 0.5), q=0.6, extra=(((0.85, 0.5), 0.95),))
    post = PostprocessConfig(min_distance=10, threshold=0.1, top_k=2, jaw_ratio=0.5)
    alone = predict_image(pred, depth, META, post, K)
    assert alone["rects"][0][0] > 450 and len(alone["grasps"]) == 2  # the slab first
    checked = predict_image(pred, depth, META, post, K, hand=HandShape())
    assert len(checked["grasps"]) == 1 and 306 <= checked["rects"][0][0] <= 334  # only the box
    hand = checked["grasps"][0]["hand"]
    # the pads aim as deep below the box's top as the picking benchmark's hand does: its fingertips stay clear of the floor
    assert hand["rotation_rad"] == 0.0 and hand["pad_depth_m"] == pytest.approx(0.75 + TopDownExecution().grasp_depth_m)
    assert hand["opening_m"] >= 0.08
    assert any("hand check: 1 grasp(s) with room" in n for n in checked["notes"])
    with pytest.raises(ValueError, match="needs the camera intrinsics.*predict --intrinsics"):
        predict_image(pred, depth, META, post, None, hand=HandShape())


def test_the_hand_check_without_intrinsics_is_refused_before_any_work(tmp_path):
    from bingrasp.model.cli import main

    np.save(tmp_path / "d.npy", _scene(24, 32))
    with pytest.raises(SystemExit, match="--hand-check: the hand check needs the camera intrinsics.*with --intrinsics"):
        main(["predict", str(tmp_path / "d.npy"), "--model", str(tmp_path / "no_model"), "--hand-check"])


def test_the_benchmark_refuses_the_hand_check_without_intrinsics(tmp_path, capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_realdepth.py"
    spec = importlib.util.spec_from_file_location("bench_realdepth", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    np.save(tmp_path / "depth_0.npy", _scene(24, 32))
    (tmp_path / "segmask_0.png").write_bytes(b"")  # found by its name; the refusal comes before anything is read
    args = ["--images", str(tmp_path), "--model", str(tmp_path / "no_model"), "--no-intrinsics", "--hand-check"]
    assert bench.main(args) == 2
    assert "--hand-check: the hand check needs the camera intrinsics" in capsys.readouterr().err
