"""Training maps and post-processing (model/maps.py, model/postprocess.py): inverses on single grasps."""

import numpy as np
import pytest

from bingrasp.common.rects import angle_difference
from bingrasp.model.data import touches_pixels
from bingrasp.model.maps import footprint, rasterise
from bingrasp.model.postprocess import (
    PostprocessConfig,
    decode,
    find_peaks,
    gaussian_filter,
    grasps_from_maps,
    maximum_filter,
    predict_grasps,
)

WIDTH_SCALE = 150.0


@pytest.mark.parametrize(
    "rect",
    [
        (60.5, 40.5, 0.0, 45.0, 18.0),
        (70.5, 50.5, 0.7, 60.0, 20.0),
        (50.5, 64.5, -1.2, 36.0, 24.0),
        (64.5, 48.5, np.pi / 2, 54.0, 16.0),
        (80.5, 60.5, -0.35, 75.0, 12.0),
    ],
)
def test_rasterise_then_postprocess_recovers_the_grasp(rect):
    maps = rasterise([rect], (120, 160))
    heads = maps.stack(WIDTH_SCALE)
    rects, qual = predict_grasps(*heads, WIDTH_SCALE, PostprocessConfig(top_k=3, jaw_ratio=rect[4] / rect[3]))
    assert len(rects) == 1  # one plateau, one peak
    got = rects[0]
    assert np.hypot(got[0] - rect[0], got[1] - rect[1]) <= 1.0
    assert angle_difference(got[2], rect[2]) < 1e-5
    assert got[3] == pytest.approx(rect[3], rel=1e-4)
    assert got[4] == pytest.approx(rect[4], rel=1e-4)
    assert qual[0] == pytest.approx(1.0, abs=0.05)


def test_centre_third_is_painted():
    rect = (80.5, 60.5, 0.0, 60.0, 20.0)  # axis-aligned: a third of 60 = 20 columns, 20 rows
    maps = rasterise([rect], (120, 160))
    rows, cols = np.nonzero(maps.quality)
    assert cols.min() == 70 and cols.max() == 90  # pixel centres 70.5..90.5 are within +-10 of 80.5
    assert rows.min() == 50 and rows.max() == 70
    assert np.all(maps.width[maps.quality > 0] == 60.0)
    assert np.all(maps.cos[maps.quality > 0] == 1.0) and np.all(maps.sin[maps.quality > 0] == 0.0)
    assert maps.quality[60, 50] == 0 and maps.quality[60, 100] == 0  # the outer thirds stay empty


def test_footprint_is_the_painted_region_and_clips_at_the_border():
    rect = (80.5, 60.5, 0.0, 60.0, 20.0)
    region, inside = footprint(rect, (120, 160))
    full = np.zeros((120, 160), bool)
    full[region] = inside
    assert np.array_equal(full, rasterise([rect], (120, 160)).quality > 0)
    region, inside = footprint((2.5, 3.5, 0.3, 60.0, 20.0), (120, 160))  # half off the top-left corner
    assert region[0].start == 0 and region[1].start == 0 and inside.shape == (region[0].stop, region[1].stop)
    assert footprint((-40.0, 60.5, 0.0, 30.0, 10.0), (120, 160)) is None  # wholly left of the image


def test_touches_pixels_is_any_painted_pixel_on_the_given_ones():
    rng = np.random.default_rng(3)
    pixels = np.zeros((90, 120), bool)
    pixels[30:45, 60:80] = True
    pixels[rng.integers(0, 90, 40), rng.integers(0, 120, 40)] = True
    n = 300
    rects = np.column_stack(
        [rng.uniform(-10, 130, n), rng.uniform(-10, 100, n), rng.uniform(-3, 3, n), rng.uniform(0.5, 60, n), rng.uniform(0.5, 30, n)]
    )
    expected = [bool((rasterise(r[None], pixels.shape).quality > 0)[pixels].any()) for r in rects]
    got = touches_pixels(rects, pixels)
    assert got.tolist() == expected and 0 < got.sum() < n
    assert not touches_pixels(rects, np.zeros_like(pixels)).any()


def test_double_angle_encoding():
    maps = rasterise([(40.5, 40.5, np.pi / 4, 60.0, 20.0)], (80, 80))
    assert maps.cos[40, 40] == pytest.approx(0.0, abs=1e-6)
    assert maps.sin[40, 40] == pytest.approx(1.0)


def test_a_tiny_grasp_still_paints_its_centre_pixel():
    maps = rasterise([(10.2, 20.7, 0.3, 1.0, 0.5)], (40, 40))
    assert maps.quality[20, 10] == 1.0
    assert maps.quality.sum() == 1.0


def test_overlap_keeps_the_better_grasp_and_quality_values():
    a = (50.5, 50.5, 0.0, 60.0, 10.0)  # paints columns 40..60 of rows 45..55
    b = (50.5, 50.5, np.pi / 2, 60.0, 10.0)  # paints rows 40..60 of columns 45..55
    maps = rasterise([a, b], (100, 100), quality=[0.9, 0.4])
    assert maps.quality[50, 50] == pytest.approx(0.9)
    assert maps.cos[50, 50] == pytest.approx(1.0)  # a's angle (0) won at the shared pixels
    assert maps.quality[42, 50] == pytest.approx(0.4)  # b alone
    assert maps.quality[50, 42] == pytest.approx(0.9)  # a alone
    maps = rasterise([a, b], (100, 100), quality=[0.4, 0.9])
    assert maps.cos[50, 50] == pytest.approx(-1.0)


def test_width_head_scaling():
    maps = rasterise([(30.5, 30.5, 0.0, 90.0, 30.0)], (60, 60))
    assert maps.stack(150.0)[3, 30, 30] == pytest.approx(0.6)


def test_gaussian_filter_matches_scipy():
    from scipy.ndimage import gaussian_filter as ref

    img = np.random.default_rng(1).random((40, 50)).astype(np.float32)
    np.testing.assert_allclose(gaussian_filter(img, 2.0), ref(img, 2.0, mode="reflect", truncate=4.0), atol=1e-5)


def test_maximum_filter_matches_scipy():
    from scipy.ndimage import maximum_filter as ref

    img = np.random.default_rng(2).random((30, 40)).astype(np.float32)
    np.testing.assert_array_equal(maximum_filter(img, 3), ref(img, size=7, mode="constant", cval=-np.inf))


def test_find_peaks_orders_and_separates():
    q = np.zeros((60, 60), np.float32)
    q[10, 10], q[12, 12], q[40, 40], q[50, 10] = 0.9, 0.8, 0.7, 0.1
    peaks = find_peaks(q, min_distance=5, threshold=0.2, k=5)
    assert peaks.tolist() == [[10, 10], [40, 40]]  # (12, 12) is too close, (50, 10) below threshold
    assert find_peaks(q, 5, 0.2, 1).tolist() == [[10, 10]]


def test_mask_restricts_peaks():
    maps = rasterise([(20.5, 20.5, 0.0, 30.0, 10.0), (60.5, 60.5, 0.0, 30.0, 10.0)], (80, 80), quality=[1.0, 0.5])
    dec = decode(*maps.stack(WIDTH_SCALE), WIDTH_SCALE)
    mask = np.zeros((80, 80), bool)
    mask[40:, 40:] = True
    rects, _ = grasps_from_maps(dec, PostprocessConfig(), mask=mask)
    assert len(rects) == 1 and rects[0][0] == pytest.approx(60.5, abs=1.0)


def test_bad_postprocess_config_is_rejected():
    with pytest.raises(ValueError, match="top_k"):
        PostprocessConfig(top_k=0)
