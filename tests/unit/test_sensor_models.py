"""Sensor models (scene/sensor_models.py): known answers for shadows, noise, quantisation, range, seeding; the training hook."""

import dataclasses

import numpy as np
import pytest

from bingrasp.scene import sensors
from bingrasp.scene.sensor_models import (
    SENSOR_MODELS,
    SENSOR_NAMES,
    apply_sensor,
    axial_sigma,
    flying_pixels,
    incidence_angle,
    lateral_jitter,
    quantise,
    sensor_model,
    sensors_for_depth,
    shadow_mask,
)

REQUIRED = ("realsense_d415", "realsense_d435", "realsense_l515", "kinect_azure_nfov", "kinect_v1", "photoneo_phoxi_m")


def _clean(name: str, **over):
    """A preset with the random effects turned off, so one effect can be measured alone."""
    base = dict(lateral_px=0.0, flying_p=0.0, steep_start_deg=89.0, steep_full_deg=90.0)
    return dataclasses.replace(sensor_model(name), **{**base, **over})


def _step(z_far=1.0, z_near=0.8, width=240, edge=120, near_right=True):
    z = np.full((6, width), z_far, np.float32)
    if near_right:
        z[:, edge:] = z_near
    else:
        z[:, :edge] = z_near
    return z


def test_every_issue_sensor_has_a_model_and_intrinsics():
    for name in REQUIRED:
        m = sensor_model(name)
        assert m.z_min_m < m.z_max_m and m.native_focal_px > 0 and m.source
        assert name in sensors.PRESET_NAMES  # the generator's camera presets know it too
    assert sensor_model("primesense").name == "kinect_v1"
    assert sensor_model("realsense_d435_720p").name == "realsense_d435"
    for old in (
        "realsense_d435",
        "realsense_d435_720p",
        "realsense_d415",
        "realsense_l515",
        "realsense_l515_xga",
        "kinect_azure_nfov",
        "vga_60deg",
    ):
        assert sensors.preset_intrinsics(old).fx > 0  # the existing preset names keep working
    with pytest.raises(KeyError, match="unknown sensor model"):
        sensor_model("kinect_v9")


@pytest.mark.parametrize("f,b", [(500.0, 0.05), (580.0, 0.075), (1190.0, 0.35)])
def test_step_edge_shadow_lies_on_the_baseline_side_with_the_geometric_width(f, b):
    z_far, z_near, edge = 1.0, 0.8, 120
    expected = f * b * (1 / z_near - 1 / z_far)  # px
    # second camera towards +u: the background just left of a near region on the right is hidden
    lost = shadow_mask(_step(z_far, z_near, edge=edge, width=400 if expected > 100 else 240), f, b, +1)
    cols = np.nonzero(lost[0])[0]
    assert abs(len(cols) - expected) <= 1
    assert cols.max() == edge - 1 and np.all(np.diff(cols) == 1)  # one band, touching the edge, on the far side
    assert (lost == lost[0]).all()  # every row alike
    # the same edge with the second camera towards -u casts no shadow (the near region is on the camera's side) ...
    assert not shadow_mask(_step(z_far, z_near, edge=edge), f, b, -1).any()
    # ... and a near region on the left shadows the background on its right then
    lost = shadow_mask(_step(z_far, z_near, edge=edge, near_right=False), f, b, -1)
    cols = np.nonzero(lost[0])[0]
    assert abs(len(cols) - expected) <= 1 and cols.min() == edge


def test_a_plane_casts_no_shadow_and_holes_are_not_marked():
    u = np.arange(200, dtype=np.float32)
    tilted = np.tile(0.8 + 0.001 * u, (4, 1))  # a slanted plane: no occlusion
    assert not shadow_mask(tilted, 500, 0.05, +1).any()
    z = _step()
    z[:, 100:110] = 0
    assert not shadow_mask(z, 500, 0.05, +1)[:, 100:110].any()


def test_apply_sensor_loses_the_shadow_and_keeps_the_rest():
    m = _clean("realsense_d435", depth_unit_m=0.0, subpixel_steps=0)
    z = _step()
    out = apply_sensor(z, m, np.random.default_rng(0), focal_px=500.0)
    width = 500 * m.baseline_m * (1 / 0.8 - 1 / 1.0)
    assert (out[:, 120 - int(width) : 120] == 0).all()
    assert (out[:, : 120 - int(width) - 2] > 0).all() and (out[:, 122:] > 0).all()


@pytest.mark.parametrize(
    "name,z1,z2,s1,s2",
    [
        ("kinect_v1", 1.0, 2.0, 0.0012 + 0.0019 * 0.6**2, 0.0012 + 0.0019 * 1.6**2),  # Nguyen et al. 2012
        ("realsense_d435", 0.5, 1.5, None, None),  # z^2 * 0.08 / (f b)
        ("realsense_l515", 0.5, 2.0, 0.002 + 0.0005 * 0.5, 0.002 + 0.0005 * 2.0),
        ("photoneo_phoxi_m", 0.6, 1.0, 0.0001 * (0.6 / 0.65) ** 2, 0.0001 * (1.0 / 0.65) ** 2),
    ],
)
def test_axial_noise_at_two_distances_matches_the_model(name, z1, z2, s1, s2):
    m = _clean(name, depth_unit_m=0.0, subpixel_steps=0)
    if s1 is None:
        s1, s2 = (z**2 * 0.08 / (m.native_focal_px * m.baseline_m) for z in (z1, z2))
    rng = np.random.default_rng(3)
    for z, s in ((z1, s1), (z2, s2)):
        assert float(axial_sigma(m, np.float32(z))) == pytest.approx(s, rel=1e-4)
        plane = np.full((200, 200), z, np.float32)  # frontal: angle of incidence 0 at the centre, < 15 deg at the corners
        out = apply_sensor(plane, m, rng, focal_px=m.native_focal_px * 2)
        err = out[out > 0] - z
        assert err.size > 39000
        assert abs(err.mean()) < 4 * s / np.sqrt(err.size)
        assert err.std() == pytest.approx(s, rel=0.03)  # sampling error of a std from 40,000 draws: ~0.4 %


def test_kinect_noise_grows_with_the_angle_of_incidence():
    m = sensor_model("kinect_v1")
    z = np.float32(1.0)
    assert float(axial_sigma(m, z, np.float32(np.radians(60)))) > float(axial_sigma(m, z, np.float32(0))) + 1e-4


def test_quantisation_steps():
    kin = _clean("kinect_v1", depth_unit_m=0.0)
    z = np.linspace(0.9, 1.1, 2001, dtype=np.float32)[None, :]
    q = quantise(kin, z)
    fb = kin.native_focal_px * kin.baseline_m
    d = fb / q
    np.testing.assert_allclose(d * 8, np.round(d * 8), atol=1e-3)  # 1/8 px disparity steps
    steps = np.diff(np.unique(q))
    assert steps.mean() == pytest.approx(1.0**2 / (8 * fb), rel=0.1)  # dz = z^2 / (8 f b): ~2.9 mm at 1 m
    tof = sensor_model("kinect_azure_nfov")
    qt = quantise(tof, z)
    np.testing.assert_allclose(qt * 1000, np.round(qt * 1000), atol=1e-3)  # 1 mm
    assert quantise(tof, np.zeros((2, 2), np.float32)).max() == 0


def test_valid_range_and_invalid_pixels_are_zero():
    for name in REQUIRED:
        m = _clean(name)
        rng = np.random.default_rng(0)
        assert not apply_sensor(np.full((20, 20), m.z_min_m * 0.8, np.float32), m, rng).any()
        assert not apply_sensor(np.full((20, 20), m.z_max_m * 1.2, np.float32), m, rng).any()
        mid = np.full((20, 20), (m.z_min_m + min(m.z_max_m, 2.0)) / 2, np.float32)
        mid[5, 5] = 0
        out = apply_sensor(mid, m, rng)
        assert out[5, 5] == 0 and (out > 0).sum() == 399
    assert sensors_for_depth(1.05) and all(SENSOR_MODELS[n].z_min_m <= 1.05 <= SENSOR_MODELS[n].z_max_m for n in sensors_for_depth(1.05))
    assert "photoneo_phoxi_m" not in sensors_for_depth(1.5)


def test_steep_surfaces_drop_out():
    m = _clean("kinect_v1", steep_start_deg=70.0, steep_full_deg=85.0)
    f = 500.0
    u = (np.arange(200) + 0.5 - 100) / f
    slope = np.tan(np.radians(80.0))  # plane Z = 1 + slope * X: 80 deg to the optical axis at the centre
    z = np.tile((1 / (1 - slope * u)).astype(np.float32), (200, 1))[:, 80:120]
    theta = incidence_angle(z, f, cx=20.0, cy=100.0)
    assert np.degrees(theta[100, 20]) == pytest.approx(80.0, abs=0.5)
    out = apply_sensor(z, m, np.random.default_rng(1), focal_px=f, cx=20.0, cy=100.0)
    lost = (out[90:110, 15:25] == 0).mean()
    assert lost == pytest.approx(10 / 15, abs=0.1)
    flat = apply_sensor(np.full((50, 50), 1.0, np.float32), m, np.random.default_rng(1), focal_px=f)
    assert (flat > 0).all()


def test_dark_and_specular_pixels_drop_out_when_given():
    m = _clean("realsense_l515")
    z = np.full((40, 40), 1.0, np.float32)
    albedo = np.ones_like(z)
    albedo[:, :20] = 0.0
    spec = np.zeros(z.shape, bool)
    spec[:20, 20:] = True
    out = apply_sensor(z, m, np.random.default_rng(0), albedo=albedo, specular=spec)
    assert (out[:, :20] == 0).all()
    assert (out[:20, 20:] == 0).mean() == pytest.approx(m.specular_p, abs=0.12)
    assert (out[20:, 20:] > 0).all()


def test_flying_pixels_lie_between_foreground_and_background_at_edges_only():
    z = _step(1.0, 0.8)
    out = flying_pixels(z, 1.0, np.random.default_rng(0))
    changed = out != z
    assert changed[:, 118:122].any() and not changed[:, :118].any() and not changed[:, 122:].any()
    assert ((out[changed] > 0.8) & (out[changed] < 1.0)).all()


def test_lateral_jitter_moves_an_edge_by_about_sigma():
    z = _step(1.0, 0.8, width=240)
    z = np.repeat(z, 400, axis=0)[:2000]
    out = lateral_jitter(z, 1.0, np.random.default_rng(0))
    assert set(np.unique(out)) <= {np.float32(1.0), np.float32(0.8)}
    moved = (out != z).mean(axis=0)
    assert moved[:115].max() == 0 and moved[125:].max() == 0
    # P(|round(N(0,1))| >= 1) = P(|N| >= 0.5) = 0.617, half of them towards the other side
    assert moved[119] == pytest.approx(0.617 / 2, abs=0.03)
    np.testing.assert_array_equal(lateral_jitter(z, 0.0, np.random.default_rng(0)), z)


def test_reproducible_with_the_seed():
    z = _step()
    for name in SENSOR_NAMES:
        a = apply_sensor(z, name, np.random.default_rng(7), focal_px=500.0)
        b = apply_sensor(z, name, np.random.default_rng(7), focal_px=500.0)
        c = apply_sensor(z, name, np.random.default_rng(8), focal_px=500.0)
        np.testing.assert_array_equal(a, b)
        assert not np.array_equal(a, c)
    with pytest.raises(ValueError, match=r"\(H, W\)"):
        apply_sensor(np.zeros((2, 2, 2), np.float32), "kinect_v1", np.random.default_rng(0))


def test_training_hook_applies_the_sensor_model():
    from bingrasp.model.augment import AugmentConfig, sensor_effects
    from bingrasp.model.config import ConfigError, TrainConfig, load_config

    z = np.full((120, 120), 1.0, np.float32)
    z[40:80, 40:80] = 0.9
    out = sensor_effects(np.random.default_rng(0), z, AugmentConfig(sensor="kinect_v1", holes_max=0), focal_px=500.0)
    width = 500 * 0.075 * (1 / 0.9 - 1)
    assert (out[45:75, 40 - int(width) : 40] == 0).all()  # the projector shadow left of the near square
    assert (out[45:75, 82:86] > 0).all()  # the far side of the square keeps its depth (the edge pixel itself is steep)
    mix = [sensor_effects(np.random.default_rng(s), z, AugmentConfig(sensor="mix", holes_max=0), focal_px=500.0) for s in range(6)]
    assert len({m.tobytes() for m in mix}) == 6
    with pytest.raises(ValueError, match="sensor"):
        AugmentConfig(sensor="kinect_v9")
    assert TrainConfig().sensor == "mix"
    assert load_config("quick", None, {"sensor": "none"}).sensor == "none"
    with pytest.raises(ConfigError, match=r"\[train\] sensor"):
        TrainConfig(sensor="kinect_v9")


def test_generic_share_of_the_mix_gets_the_generic_noise():
    from bingrasp.model.augment import AugmentConfig, sensor_effects
    from bingrasp.model.config import ConfigError, TrainConfig

    z = np.full((120, 120), 1.0, np.float32)
    z[40:80, 40:80] = 0.9

    def effects(seed, **kw):
        return sensor_effects(np.random.default_rng(seed), z, AugmentConfig(holes_max=0, edge_dropout=0.0, **kw), focal_px=500.0)

    for seed in range(4):
        # share 1: every crop the generic noise, drawn after the one draw that decides it
        rng = np.random.default_rng(seed)
        rng.random()
        generic = sensor_effects(rng, z, AugmentConfig(sensor="none", holes_max=0, edge_dropout=0.0), focal_px=500.0)
        np.testing.assert_array_equal(effects(seed, sensor="mix", sensor_generic_share=1.0), generic)
        assert (generic > 0).all()  # the generic noise casts no shadow; a sensor model does (above)
        # share 0: the plain mix, the same random stream
        np.testing.assert_array_equal(effects(seed, sensor="mix", sensor_generic_share=0.0), effects(seed, sensor="mix"))
    half = [effects(seed, sensor="mix", sensor_generic_share=0.5) for seed in range(40)]
    shadowed = sum(bool((h == 0).any()) for h in half)
    assert 8 <= shadowed <= 32  # about half the crops a sensor model (with its shadow), the rest the generic noise
    with pytest.raises(ValueError, match="sensor_generic_share"):
        AugmentConfig(sensor="mix", sensor_generic_share=1.5)
    with pytest.raises(ConfigError, match="sensor_generic_share"):
        TrainConfig(sensor_generic_share=-0.1)


def test_written_sensor_readings_are_seeded_by_scene_and_sensor():
    from bingrasp.scene.sensor_depth import sensor_file, sensor_readings

    depth = np.full((60, 80), 0.8, np.float32)
    depth[20:40, 30:50] = 0.7  # a box on a table: shadows and noise to make
    K = np.array([[300.0, 0, 40], [0, 300.0, 30], [0, 0, 1]])
    a = sensor_readings(depth, K, ("kinect_v1", "primesense"), scene_seed=5)
    assert list(a) == ["kinect_v1"]  # an alias names the same sensor: one reading
    assert sensor_file("primesense") == "depth_kinect_v1.npy"
    b = sensor_readings(depth, K, ("kinect_v1",), scene_seed=5)
    c = sensor_readings(depth, K, ("kinect_v1",), scene_seed=6)
    assert np.array_equal(a["kinect_v1"], b["kinect_v1"]) and not np.array_equal(a["kinect_v1"], c["kinect_v1"])
    reading = a["kinect_v1"]
    err = np.abs(reading[reading > 0] - depth[reading > 0])
    assert (reading == 0).any() and 0 < np.median(err) < 0.01  # holes, noise of millimetres (edges may read the other side)


def test_the_scenes_incidence_warped_to_a_crop_is_the_crops_own():
    """Training works the angle of incidence out once per scene and warps it to each rotated, zoomed crop."""
    import cv2

    from bingrasp.model.augment import _cv_matrix

    f, cx, cy = 400.0, 160.0, 120.0
    v, u = np.mgrid[0:240, 0:320] + 0.5
    z = (1.0 / (0.3 * (u - cx) / f + 0.1 * (v - cy) / f + 1.0)).astype(np.float32)  # a tilted plane
    c, s = np.cos(np.radians(30)) * 1.2, np.sin(np.radians(30)) * 1.2
    L = np.array([[c, -s], [s, c]])
    A = np.hstack([L, (np.array([50.0, 50.0]) - L @ np.array([160.0, 120.0]))[:, None]])
    B = _cv_matrix(A)
    crop = cv2.warpAffine(z, B, (100, 100), flags=cv2.INTER_LINEAR)
    warped = cv2.warpAffine(incidence_angle(z, f, cx, cy), B, (100, 100), flags=cv2.INTER_LINEAR)
    principal = A[:, :2] @ np.array([cx, cy]) + A[:, 2]
    own = incidence_angle(crop, f * 1.2, *principal)
    assert np.degrees(np.abs(own - warped)[2:-2, 2:-2]).max() < 0.5 and np.degrees(own).mean() > 10
    m = sensor_model("kinect_v1")
    a = apply_sensor(crop, m, np.random.default_rng(1), focal_px=f * 1.2, cx=principal[0], cy=principal[1])
    b = apply_sensor(crop, m, np.random.default_rng(1), focal_px=f * 1.2, cx=principal[0], cy=principal[1], incidence=own)
    np.testing.assert_array_equal(a, b)  # given or worked out, the same angles give the same reading


@pytest.mark.parametrize("sigma", [0.3, 1.0, 2.5])
def test_rounded_gaussian_table_gives_the_rounded_normal(sigma):
    import math

    from bingrasp.scene.sensor_models import rounded_gaussian_table

    table = rounded_gaussian_table(sigma)
    assert table.size == 1 << 16 and (np.diff(table) >= 0).all()
    phi = lambda x: 0.5 * (1 + math.erf(x / (sigma * math.sqrt(2))))  # noqa: E731
    for k in range(-3, 4):
        assert (table == k).mean() == pytest.approx(phi(k + 0.5) - phi(k - 0.5), abs=2.0**-15)
        assert (table == k).sum() == (table == -k).sum()  # symmetric to the code: no drift of the image
    assert table.mean() == 0.0


def _brute_shadow(z, f, b):
    """Pixel u is hidden when some pixel j > u lands at or before it in the second view (j - f b / z_j <= u - f b / z_u)."""
    out = np.zeros(z.shape, bool)
    for r in range(z.shape[0]):
        for u in range(z.shape[1]):
            if z[r, u] > 0:
                x_u = u - f * b / z[r, u]
                out[r, u] = any(z[r, j] > 0 and j - f * b / z[r, j] <= x_u - 1e-4 for j in range(u + 1, z.shape[1]))
    return out


def _brute_range(z):
    """(min of the valid depth, max) over each pixel's 3x3 neighbourhood inside the image (0: no valid depth)."""
    lo, hi = np.zeros_like(z), np.zeros_like(z)
    for r in range(z.shape[0]):
        for c in range(z.shape[1]):
            win = z[max(r - 1, 0) : r + 2, max(c - 1, 0) : c + 2]
            lo[r, c] = win[win > 0].min() if (win > 0).any() else 0
            hi[r, c] = win.max()
    return lo, hi


@pytest.mark.parametrize("shape", [(7, 9), (1, 12), (12, 1), (2, 2)])
def test_shadow_and_neighbour_range_match_brute_force_on_rough_depth(shape):
    from bingrasp.scene.sensor_models import _neighbour_range

    rng = np.random.default_rng(sum(shape))
    z = rng.uniform(0.4, 1.2, shape).astype(np.float32)
    z[rng.random(shape) < 0.2] = 0  # holes
    np.testing.assert_array_equal(shadow_mask(z, 500.0, 0.05), _brute_shadow(z, 500.0, 0.05))
    np.testing.assert_array_equal(shadow_mask(z, 500.0, 0.05, -1), _brute_shadow(z[:, ::-1], 500.0, 0.05)[:, ::-1])
    lo, hi = _neighbour_range(z)
    lo_ref, hi_ref = _brute_range(z)
    np.testing.assert_array_equal(lo, lo_ref)
    np.testing.assert_array_equal(hi, hi_ref)
