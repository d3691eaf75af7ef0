"""Depth as real sensors deliver it: noise, holes and shadows from exact depth (plain numpy, no bpy, no torch).

``apply_sensor(depth, model, rng, focal_px=...)`` turns exact z-depth (metres, 0 = no
reading) into what a sensor of :data:`SENSOR_MODELS` would report, in this order:

1. lateral noise: each pixel reads the exact depth of a neighbour displaced by a rounded
   Gaussian of ``lateral_px`` (native pixels, scaled to the image's focal length);
2. flying pixels: on depth discontinuities a pixel reads a mix of the foreground and the
   background depth (probability ``flying_p``);
3. axial noise growing with distance (and with the angle of incidence where the model
   says so), :func:`axial_sigma`:
   ``nguyen2012`` (Kinect v1 / Primesense, Nguyen, Izadi, Lovell 2012):
   ``0.0012 + 0.0019 (z - 0.4)^2 + 0.0001 / sqrt(z) * theta^2 / (pi/2 - theta)^2`` m;
   ``stereo`` (RealSense D4xx, Intel's RMS-error formula): ``z^2 * s / (f * b)``, subpixel
   ``s`` ~0.08 px, ``f`` the sensor's native focal length, ``b`` the stereo baseline;
   ``linear`` (ToF: L515, Azure Kinect): ``a + c z``; ``triangulation`` (PhoXi):
   ``sigma0 * (z / z0)^2``;
4. quantisation: disparity sensors quantise ``d = f b / z`` to ``1 / subpixel_steps`` px,
   then every sensor rounds to its depth unit (``depth_unit_m``, 1 mm for most);
5. missing pixels: the projector's or second camera's occlusion shadow
   (:func:`shadow_mask`, geometric: the ray from the projector / second camera to the
   pixel's 3-D point is blocked), dropout on steep surfaces (angle of incidence from the
   normals of the depth, :func:`incidence_angle`), and, when given, on dark (``albedo``)
   or specular (``specular``) pixels;
6. the valid range: readings outside ``[z_min_m, z_max_m]`` become 0.

Every random draw comes from the Generator passed in. The presets themselves (the table
of :class:`SensorModel` with the data sheets and papers named in each ``source``) live in
scene/sensor_presets.py and are re-exported here.
"""

from __future__ import annotations

import functools
import math
import statistics

import numpy as np

from .sensor_presets import SENSOR_MODELS, SENSOR_NAMES, SensorModel, sensor_model, sensors_for_depth

__all__ = [
    "SensorModel",
    "SENSOR_MODELS",
    "SENSOR_NAMES",
    "sensor_model",
    "apply_sensor",
    "shadow_mask",
    "incidence_angle",
    "axial_sigma",
    "quantise",
    "lateral_jitter",
    "flying_pixels",
    "sensors_for_depth",
]


def shadow_mask(depth: np.ndarray, focal_px: float, baseline_m: float, baseline_dir: int = 1) -> np.ndarray:
    """Pixels the projector / second camera cannot see (bool (H, W)).

    Rectified geometry: the second camera (or projector) sits ``baseline_m`` from the depth camera
    towards ``baseline_dir`` * u. A point at pixel u with disparity d = f b / z appears there at
    u - d (for +u); it is hidden when a pixel j > u projects at or before it (j - d_j <= u - d_u).
    One reversed running minimum per row finds all of them: a step edge from z_far to z_near
    casts a shadow of f b (1/z_near - 1/z_far) px on the background, on the side away from the
    second camera. Pixels without depth cast no shadow and are not marked.
    """
    z = np.asarray(depth, dtype=np.float32)
    if baseline_dir < 0:
        return shadow_mask(z[:, ::-1], focal_px, baseline_m, 1)[:, ::-1]
    valid = z > 0
    x2 = np.divide(np.float32(-focal_px * baseline_m), z, out=np.full(z.shape, np.inf, np.float32), where=valid)
    np.add(x2, np.arange(z.shape[1], dtype=np.float32)[None, :], out=x2, where=valid)  # u - d: where each point lands in the second view
    # min over j > u: reversed cumulative minimum, shifted by one column
    after = np.full_like(x2, np.inf)
    np.minimum.accumulate(x2[:, :0:-1], axis=1, out=after[:, -2::-1])
    x2 -= np.float32(1e-4)
    return valid & (after <= x2)


def _gradient(z: np.ndarray, axis: int) -> np.ndarray:
    """Central differences along ``axis``; one-sided beside a pixel without depth (0) or the image border, 0 between two."""
    zt = z if axis == 1 else z.T
    g = np.zeros_like(zt)
    prev, mid, nxt = zt[:, :-2], zt[:, 1:-1], zt[:, 2:]
    has_prev, has_next = prev > 0, nxt > 0
    inner = np.where(has_next, nxt - mid, 0)  # one-sided forward, replaced below where both sides or only prev
    np.copyto(inner, mid - prev, where=has_prev & ~has_next)
    np.copyto(inner, (nxt - prev) * np.float32(0.5), where=has_prev & has_next)
    g[:, 1:-1] = inner
    if zt.shape[1] > 1:
        g[:, 0] = np.where(zt[:, 1] > 0, zt[:, 1] - zt[:, 0], 0)  # the border: one-sided inwards
        g[:, -1] = np.where(zt[:, -2] > 0, zt[:, -1] - zt[:, -2], 0)
    g[zt <= 0] = 0
    return (g if axis == 1 else g.T).astype(np.float32, copy=False)


def incidence_angle(depth: np.ndarray, focal_px: float, cx: float | None = None, cy: float | None = None) -> np.ndarray:
    """Angle (rad) between each pixel's viewing ray and the surface normal estimated from the depth (central differences).

    With X = x z, Y = y z (x = (u - cx) / f, y = (v - cy) / f) the normal of the surface is
    proportional to (-z_u, -z_v, z / f + x z_u + y z_v) and its dot product with the ray (x, y, 1) is z / f.
    """
    z = np.asarray(depth, dtype=np.float32)
    h, w = z.shape
    cx = w / 2.0 if cx is None else cx
    cy = h / 2.0 if cy is None else cy
    x = ((np.arange(w, dtype=np.float32) + 0.5 - cx) / focal_px)[None, :]
    y = ((np.arange(h, dtype=np.float32) + 0.5 - cy) / focal_px)[:, None]
    zv, zu = _gradient(z, 0), _gradient(z, 1)
    zf = z / np.float32(focal_px)
    nz = zf + x * zu + y * zv
    norm_n = np.sqrt(zu * zu + zv * zv + nz * nz)
    norm_ray = np.sqrt(x * x + y * y + 1)
    cos = np.abs(zf) / np.maximum(norm_n * norm_ray, 1e-12)
    return np.arccos(np.clip(cos, 0.0, 1.0)).astype(np.float32)


def axial_sigma(model: SensorModel, z: np.ndarray, theta: np.ndarray | None = None) -> np.ndarray:
    """Axial (depth) noise std in metres at depth ``z`` (and angle of incidence ``theta`` rad, Kinect v1 only)."""
    z = np.asarray(z, dtype=np.float32)
    p = model.noise_params
    if model.noise_model == "nguyen2012":
        s = 0.0012 + 0.0019 * (z - 0.4) ** 2
        if theta is not None:
            t = np.minimum(np.asarray(theta, np.float32), np.float32(np.radians(85.0)))
            s = s + 0.0001 / np.sqrt(np.maximum(z, 1e-3)) * t**2 / (np.pi / 2 - t) ** 2
    elif model.noise_model == "stereo":
        s = z**2 * p[0] / (model.native_focal_px * model.baseline_m)
    elif model.noise_model == "linear":
        s = p[0] + p[1] * z
    else:  # triangulation
        s = p[0] * (z / p[1]) ** 2
    return np.asarray(s, dtype=np.float32)


def quantise(model: SensorModel, z: np.ndarray) -> np.ndarray:
    """Depth as the sensor's disparity steps and depth unit allow (0 stays 0)."""
    z = np.asarray(z, dtype=np.float32)
    valid = z > 0
    out = z.copy()
    if model.disparity_based:
        fb = np.float32(model.native_focal_px * model.baseline_m)
        steps = np.float32(model.subpixel_steps)
        d = np.divide(fb * steps, z, out=np.ones_like(z), where=valid)
        np.round(d, out=d)  # disparity in 1 / steps px
        valid &= d > 0
        np.divide(fb * steps, d, out=out, where=valid)
    if model.depth_unit_m > 0:
        unit = np.float32(model.depth_unit_m)
        out /= unit
        np.round(out, out=out)
        out *= unit
    out[~valid] = 0
    return out


CODE_BITS = 16  # resolution of the rounded-Gaussian tables: probabilities in steps of 2**-16


def rounded_gaussian_table(sigma_px: float) -> np.ndarray:
    """The displacement (px; int8, int32 beyond 127 px) of each of the 2**16 equally likely codes, ascending: ``k`` and ``-k`` take
    the same number of codes, within two codes of ``2**16 P(round(N(0, sigma_px)) = k)`` (the tails beyond 6 sigma
    on the outermost entries), so a uniform code is the rounded Gaussian to within 2**-15 in each probability."""
    n, reach = 1 << CODE_BITS, int(np.ceil(6 * sigma_px)) + 1
    phi = [0.5 * (1 + math.erf((k + 0.5) / (sigma_px * math.sqrt(2)))) for k in range(reach)]  # P(N < k + 1/2)
    p = np.array([2 * phi[0] - 1] + [phi[k] - phi[k - 1] for k in range(1, reach)] + [1 - phi[-1]])  # k = 0 .. reach, one side
    counts = np.floor(p * n).astype(np.int64)
    short = n - counts[0] - 2 * int(counts[1:].sum())
    if short % 2:  # the centre takes the odd code, the pairs the rest by their largest remainders
        counts[0], short = counts[0] + 1, short - 1
    counts[1 + np.argsort(-(p[1:] * n - counts[1:]), kind="stable")[: short // 2]] += 1
    k = np.arange(-reach, reach + 1, dtype=np.int8 if reach <= 127 else np.int32)
    return np.repeat(k, np.concatenate([counts[:0:-1], counts]))


@functools.lru_cache(maxsize=1)
def normal_table() -> np.ndarray:
    """N(0, 1) at the midpoints of 2**16 equally likely bins (the inverse CDF, float32, scaled to unit variance):
    a uniform 16-bit code through it is a standard normal draw, cut at +-4.3 sigma (a 1 in 65,536 tail), in
    a third of the time of ``rng.standard_normal``."""
    n, dist = 1 << CODE_BITS, statistics.NormalDist()
    table = np.array([dist.inv_cdf((c + 0.5) / n) for c in range(n)], dtype=np.float64)
    return (table / table.std()).astype(np.float32)


def standard_normal(rng: np.random.Generator, shape) -> np.ndarray:
    """Standard normal float32 draws of ``shape`` through :func:`normal_table`."""
    return normal_table()[rng.integers(0, 1 << CODE_BITS, size=shape, dtype=np.uint16)]


def lateral_jitter(depth: np.ndarray, sigma_px: float, rng: np.random.Generator) -> np.ndarray:
    """Each pixel reads the depth of a neighbour displaced by rounded N(0, sigma_px) in u and v (clamped at the border).

    The displacements come from one draw of 16-bit codes through :func:`rounded_gaussian_table` (a third of the
    time of two Gaussian fields and a rounding)."""
    z = np.asarray(depth, dtype=np.float32)
    if sigma_px <= 0:
        return z.copy()
    h, w = z.shape
    table = rounded_gaussian_table(sigma_px)
    codes = rng.integers(0, 1 << CODE_BITS, size=(2, h, w), dtype=np.uint16)
    rows = np.take(table, codes[0]).astype(np.int32)
    rows += np.arange(h, dtype=np.int32)[:, None]
    np.clip(rows, 0, h - 1, out=rows)
    cols = np.take(table, codes[1]).astype(np.int32)
    cols += np.arange(w, dtype=np.int32)[None, :]
    np.clip(cols, 0, w - 1, out=cols)
    rows *= w
    rows += cols
    return np.take(z.ravel(), rows)


def _neighbour_range(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) of the valid depth over each pixel's 3x3 neighbourhood, the border replicated (0: no valid depth
    around); separable: along rows, then columns, each a running pass over the two neighbours in place."""
    lo = np.where(z > 0, z, np.float32(np.inf))
    hi = z.copy()
    for axis in (0, 1):
        for a, op in ((lo, np.minimum), (hi, np.maximum)):
            before = a.copy()
            v, b = (a, before) if axis == 0 else (a.T, before.T)
            op(v[1:], b[:-1], out=v[1:])
            op(v[:-1], b[1:], out=v[:-1])
    lo[np.isinf(lo)] = 0
    return lo, hi


def flying_pixels(depth: np.ndarray, p: float, rng: np.random.Generator, threshold_m: float = 0.01) -> np.ndarray:
    """Depth where pixels on a discontinuity (neighbourhood spread > ``threshold_m``) read, with probability ``p``,
    a uniform mix of the nearest and farthest depth around them."""
    z = np.asarray(depth, dtype=np.float32)
    if p <= 0:
        return z.copy()
    lo, hi = _neighbour_range(z)
    fly = rng.random(z.shape, dtype=np.float32) < np.float32(p)
    fly &= z > 0
    fly &= hi - lo > threshold_m
    edge = np.flatnonzero(fly)
    out = z.copy()
    lo_e = lo.ravel()[edge]
    out.ravel()[edge] = lo_e + rng.random(edge.size, dtype=np.float32) * (hi.ravel()[edge] - lo_e)  # a mix only where a pixel flies
    return out


def apply_sensor(
    depth: np.ndarray,
    model: SensorModel | str,
    rng: np.random.Generator,
    focal_px: float | None = None,
    cx: float | None = None,
    cy: float | None = None,
    albedo: np.ndarray | None = None,
    specular: np.ndarray | None = None,
    incidence: np.ndarray | None = None,
) -> np.ndarray:
    """What sensor ``model`` reports for exact z-depth ``depth`` (H, W) in metres (0 = no reading); float32, 0 where invalid.

    ``focal_px``: the focal length of ``depth``'s own pixels (default the sensor's native one); shadows and
    lateral noise are in those pixels, axial noise and quantisation follow the sensor. ``albedo`` (H, W) in
    [0, 1] and ``specular`` (H, W) bool add dropout on dark and specular surfaces. ``incidence`` (H, W):
    the angle of incidence (rad) when the caller has it (training warps the scene's once per crop: a
    pixel's ray and the surface it meets do not change when the image is rotated, zoomed or cropped);
    default :func:`incidence_angle` of ``depth``.
    """
    m = sensor_model(model) if isinstance(model, str) else model
    z0 = np.asarray(depth, dtype=np.float32)
    if z0.ndim != 2:
        raise ValueError(f"depth must be (H, W), got shape {z0.shape}")
    f = float(m.native_focal_px if focal_px is None else focal_px)
    valid0 = z0 > 0
    z = lateral_jitter(z0, m.lateral_px * f / m.native_focal_px, rng)
    z = flying_pixels(z, m.flying_p, rng)
    theta = incidence_angle(z0, f, cx, cy) if incidence is None else np.asarray(incidence, np.float32)
    z = z + standard_normal(rng, z.shape) * axial_sigma(m, z, theta if m.noise_model == "nguyen2012" else None)
    z = quantise(m, np.where(valid0 & (z > 0), z, 0))
    lost = shadow_mask(z0, f, m.baseline_m, m.baseline_dir)
    a0, a1 = np.radians(m.steep_start_deg), np.radians(m.steep_full_deg)
    p_steep = np.subtract(theta, np.float32(a0))
    p_steep /= np.float32(max(a1 - a0, 1e-6))
    lost |= rng.random(z.shape, dtype=np.float32) < p_steep  # a probability above 1 always, below 0 never
    if albedo is not None:
        a = np.asarray(albedo, dtype=np.float32)
        lost |= rng.random(z.shape, dtype=np.float32) < np.clip((m.dark_albedo - a) / m.dark_albedo, 0, 1)
    if specular is not None:
        lost |= np.asarray(specular, bool) & (rng.random(z.shape, dtype=np.float32) < m.specular_p)
    lost |= (z < m.z_min_m) | (z > m.z_max_m)
    return np.where(lost, 0, z).astype(np.float32)
