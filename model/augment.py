"""Training samples: a crop of a scene with its target maps, augmented from a seeded Generator.

The view is a similarity transform (rotation, zoom, crop) applied to the depth with
OpenCV and to the rectangles exactly; the maps are rasterised after the transform,
so they stay exact. Sensor effects follow: with ``sensor`` a sensor model of
scene/sensor_models.py (``mix``: a random one per crop among those whose valid range
holds the crop) turns the crop's exact depth into that sensor's reading (shadows on its
baseline side, steep-surface dropout, axial and lateral noise, flying pixels,
quantisation, range), at the crop's own focal length (the camera's times the zoom);
with ``sensor = "none"`` (and in a ``sensor_generic_share`` of the ``mix`` crops) the
generic noise growing with depth squared and missing pixels on depth edges stand in.
Elliptical dropouts follow either way, then hole filling and normalisation as at inference.
With ``occluders``, a share of the crops first gets a foreground occluder (model/occluders.py)
nearer than anything in the crop; no grasp is learned on it or where the hand would touch it.
Validation samples use the same code with ``augment=False``: no rotation, zoom or noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.rects import as_rects, wrap_half_pi
from ..scene.sensor_models import SENSOR_NAMES, apply_sensor, incidence_angle, sensor_model, sensors_for_depth
from .balance import BALANCE_MODES, grasp_weights
from .data import Scene
from .depth_io import Normaliser, fill_holes
from .maps import LABEL_PIXELS, rasterise
from .occluders import clear_of, paste_occluder


@dataclass(frozen=True)
class AugmentConfig:
    """Ranges of the augmentation; lengths in pixels of the source image, depths in metres."""

    crop_size: int = 300
    rotation_rad: float = np.pi  # rotation drawn from [-r, r]
    zoom_min: float = 0.8  # image magnification drawn from [zoom_min, zoom_max]
    zoom_max: float = 1.25
    focus_grasps: float = 0.8  # probability that the crop is centred near a ground-truth grasp ...
    focus_negatives: float = 0.0  # ... on a pixel of a carrier, packaging or distractor (else anywhere in the image)
    noise_std_m: float = 0.001  # depth noise: std = noise_std_m + noise_quadratic * z^2
    noise_quadratic: float = 0.0015
    holes_max: int = 6  # elliptical dropouts per crop, drawn from [0, holes_max]
    hole_radius_px: float = 10.0
    edge_dropout: float = 0.3  # probability that a pixel on a depth edge is lost
    edge_threshold_m: float = 0.01
    heldout_margin_px: int = 5  # held-out objects' masks grown by this before they leave the loss
    positive_weight: float = 1.0  # loss weight of grasp pixels relative to the rest (1: GG-CNN's plain MSE)
    input_scale: float = 1.0  # network pixels per source pixel: every crop is also magnified by this
    sensor: str = "none"  # "none" (the generic noise above), "mix" (a random sensor model per crop) or a sensor model name
    sensor_generic_share: float = 0.0  # with "mix": probability that a crop gets the generic noise instead of a sensor model
    occluders: float = 0.0  # probability that a crop gets a foreground occluder (model/occluders.py)
    balance: str = "grasps"  # focused crops centred on any grasp alike, or as model/balance.py's other modes draw them
    label_pixels: str = "rectangle"  # a positive paints its rectangle's centre third, or only the grasped instance's pixels in it

    def __post_init__(self):
        if self.sensor not in ("none", "mix") and self.sensor not in SENSOR_NAMES:
            raise ValueError(f"sensor must be none, mix or one of {', '.join(SENSOR_NAMES)}, got {self.sensor!r}")
        if self.label_pixels not in LABEL_PIXELS:
            raise ValueError(f"label_pixels must be one of {', '.join(LABEL_PIXELS)}, got {self.label_pixels!r}")
        if self.balance not in BALANCE_MODES:
            raise ValueError(f"balance must be one of {', '.join(BALANCE_MODES)}, got {self.balance!r}")
        if not 0 < self.input_scale <= 1:
            raise ValueError(f"input_scale must be in (0, 1], got {self.input_scale}")
        if self.crop_size < 12 or self.crop_size % 12:
            raise ValueError(f"crop_size must be a positive multiple of 12 (GG-CNN's strides), got {self.crop_size}")
        if not 0 < self.zoom_min <= self.zoom_max:
            raise ValueError(f"need 0 < zoom_min <= zoom_max, got {self.zoom_min}, {self.zoom_max}")
        for name in ("rotation_rad", "noise_std_m", "noise_quadratic", "hole_radius_px", "edge_threshold_m", "positive_weight"):
            if getattr(self, name) < 0:
                raise ValueError(f"augmentation {name} must be >= 0, got {getattr(self, name)}")
        shares = (self.focus_grasps, self.focus_negatives, self.edge_dropout, self.sensor_generic_share, self.occluders)
        if not all(0 <= share <= 1 for share in shares):
            raise ValueError(
                "augmentation focus_grasps, focus_negatives, edge_dropout, sensor_generic_share and occluders must be probabilities in [0, 1]"
            )
        if self.focus_grasps + self.focus_negatives > 1:
            raise ValueError(f"focus_grasps + focus_negatives must be at most 1, got {self.focus_grasps} + {self.focus_negatives}")


@dataclass
class Sample:
    """Network input (S, S), target maps (4, S, S; 6 with the scene's room: :func:`room_maps`) and loss weights
    (S, S), all float32; the rectangles that teach (N, 5, crop pixels) and the pasted occluder's mask (S, S) or None."""

    x: np.ndarray
    y: np.ndarray
    weight: np.ndarray
    rects: np.ndarray
    occluder: np.ndarray | None = None


def view_matrix(rng: np.random.Generator, scene: Scene, cfg: AugmentConfig, augment: bool) -> np.ndarray:
    """2x3 affine from source pixel coordinates (centre of pixel (0,0) at 0.5) to crop coordinates."""
    h, w = scene.shape
    s = cfg.crop_size
    angle = float(rng.uniform(-cfg.rotation_rad, cfg.rotation_rad)) if augment else 0.0
    zoom = cfg.input_scale * (float(rng.uniform(cfg.zoom_min, cfg.zoom_max)) if augment else 1.0)
    half = 0.5 * s / zoom
    focus = rng.random() if len(scene.rects) else 1.0
    if focus < cfg.focus_grasps:
        if cfg.balance == "grasps":
            k = int(rng.integers(len(scene.rects)))
        else:
            key = ("crop_weights", cfg.balance)
            if key not in scene.cache:
                scene.cache[key] = grasp_weights(scene.instance_ids, cfg.balance, scene.grasp_types)
            k = int(rng.choice(len(scene.rects), p=scene.cache[key]))
        centre = scene.rects[k, :2] + rng.uniform(-half / 2, half / 2, size=2)
    elif focus < cfg.focus_grasps + cfg.focus_negatives and (negative := negative_pixel(rng, scene)) is not None:
        centre = negative
    else:
        centre = np.array([rng.uniform(0, w), rng.uniform(0, h)])
    centre = np.clip(centre, [min(half, w / 2), min(half, h / 2)], [max(w - half, w / 2), max(h - half, h / 2)])
    c, si = np.cos(angle) * zoom, np.sin(angle) * zoom
    L = np.array([[c, -si], [si, c]])
    t = np.array([s / 2, s / 2]) - L @ centre
    if not augment and cfg.input_scale == 1.0:
        t = np.round(t)  # a plain crop: whole-pixel shift, no resampling
    return np.hstack([L, t[:, None]])


def negative_pixel(rng: np.random.Generator, scene: Scene) -> np.ndarray | None:
    """A crop centre (u, v) on the pixels of one of the scene's negatives (Scene.negative_ids: carrier, packaging,
    distractors), the instance drawn first so a small distractor counts as much as the carrier; None without any."""
    if scene.instance_mask is None or not scene.negative_ids:
        return None
    if "negative_pixels" not in scene.cache:  # flat pixel indices per visible negative instance, once per scene
        flat = scene.instance_mask.ravel()
        found = (np.flatnonzero(flat == i).astype(np.int32) for i in scene.negative_ids)
        scene.cache["negative_pixels"] = [f for f in found if f.size]
    pixels = scene.cache["negative_pixels"]
    if not pixels:
        return None
    chosen = pixels[int(rng.integers(len(pixels)))]
    v, u = divmod(int(chosen[int(rng.integers(chosen.size))]), scene.shape[1])
    return np.array([u + 0.5, v + 0.5])


def warp_rects(rects, A: np.ndarray) -> np.ndarray:
    """Rectangles moved by the similarity ``A`` (2x3): centre mapped, angle turned, sizes scaled."""
    r = as_rects(rects).copy() if len(rects) else np.zeros((0, 5))
    if len(r) == 0:
        return r
    L = A[:, :2]
    r[:, :2] = r[:, :2] @ L.T + A[:, 2]
    d = np.stack([np.cos(r[:, 2]), np.sin(r[:, 2])], axis=1) @ L.T
    scale = np.sqrt(abs(np.linalg.det(L)))
    r[:, 2] = wrap_half_pi(np.arctan2(d[:, 1], d[:, 0]))
    r[:, 3:5] *= scale
    return r


def _cv_matrix(A: np.ndarray) -> np.ndarray:
    """The same map in OpenCV's pixel convention (pixel centres at integers)."""
    B = A.copy()
    B[:, 2] = A[:, 2] + A[:, :2] @ np.array([0.5, 0.5]) - 0.5
    return B


def sensor_effects(
    rng: np.random.Generator,
    depth: np.ndarray,
    cfg: AugmentConfig,
    focal_px: float | None = None,
    principal=None,
    incidence: np.ndarray | None = None,
) -> np.ndarray:
    """Depth as a sensor reads it (holes are 0): the sensor model of ``cfg.sensor`` at the crop's ``focal_px`` and
    principal point (or, for "none", generic noise and lost edge pixels), then elliptical holes. ``incidence``: the
    crop's angle of incidence (rad) when known (else the sensor model works it out from ``depth``)."""
    import cv2

    name = cfg.sensor
    if name == "mix" and cfg.sensor_generic_share > 0 and rng.random() < cfg.sensor_generic_share:
        name = "none"  # drawn only when the share is set, so a plain mix keeps its random stream
    if name == "mix":
        valid = depth[depth > 0]
        candidates = sensors_for_depth(float(np.median(valid)) if valid.size else 1.0)
        name = candidates[int(rng.integers(len(candidates)))]
    if name != "none":
        cx, cy = (None, None) if principal is None else principal
        d = apply_sensor(depth, sensor_model(name), rng, focal_px=focal_px, cx=cx, cy=cy, incidence=incidence)
    else:
        d = depth + rng.standard_normal(depth.shape).astype(np.float32) * (cfg.noise_std_m + cfg.noise_quadratic * depth**2)
    holes = np.zeros(depth.shape, np.uint8)
    for _ in range(int(rng.integers(0, cfg.holes_max + 1))):
        centre = (int(rng.integers(depth.shape[1])), int(rng.integers(depth.shape[0])))
        axes = tuple(int(a) for a in rng.uniform(1, cfg.hole_radius_px + 1, size=2))
        cv2.ellipse(holes, centre, axes, float(rng.uniform(0, 180)), 0, 360, 1, -1)
    if cfg.edge_dropout > 0 and name == "none":
        gx = cv2.Sobel(depth, cv2.CV_32F, 1, 0, ksize=3) / 8
        gy = cv2.Sobel(depth, cv2.CV_32F, 0, 1, ksize=3) / 8
        edge = np.hypot(gx, gy) > cfg.edge_threshold_m
        holes |= (edge & (rng.random(depth.shape) < cfg.edge_dropout)).astype(np.uint8)
    d[holes.astype(bool)] = 0.0
    return d


def _incidence(scene: Scene, filled: np.ndarray) -> np.ndarray:
    """The scene's angle of incidence (rad) on its hole-filled depth, computed once per scene."""
    if "incidence" not in scene.cache:
        K = scene.K
        scene.cache["incidence"] = incidence_angle(filled, float(np.sqrt(K[0, 0] * K[1, 1])), float(K[0, 2]), float(K[1, 2]))
    return scene.cache["incidence"]


def _prepared(scene: Scene, normaliser: Normaliser):
    """Hole-filled depth and normalisation parameters of a scene, computed once per scene."""
    key = ("prepared", normaliser)
    cache = scene.cache
    if key not in cache:
        cache[key] = (fill_holes(scene.depth), normaliser.params(scene.depth))
    return cache[key]


def make_sample(
    scene: Scene,
    rng: np.random.Generator,
    cfg: AugmentConfig,
    normaliser: Normaliser,
    width_scale: float,
    heldout_instances=(),
    augment: bool = True,
) -> Sample:
    """One training (or, with ``augment=False``, validation) sample from ``scene``."""
    import cv2

    filled, params = _prepared(scene, normaliser)
    A = view_matrix(rng, scene, cfg, augment)
    s = cfg.crop_size
    B = _cv_matrix(A)
    depth = cv2.warpAffine(filled, B, (s, s), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    occluder = None
    if augment:
        zoom = float(np.sqrt(abs(np.linalg.det(A[:, :2]))))
        focal = float(np.sqrt(scene.K[0, 0] * scene.K[1, 1])) * zoom
        principal = A[:, :2] @ np.array([scene.K[0, 2], scene.K[1, 2]]) + A[:, 2]
        if cfg.occluders > 0 and rng.random() < cfg.occluders:  # drawn only when set, so other runs keep their stream
            depth, occluder = paste_occluder(rng, depth, focal)
        incidence = None  # with an occluder the sensor model finds the crop's angles itself
        if cfg.sensor != "none" and occluder is None:  # the same rays meet the same surfaces in the crop: warp the scene's angles
            incidence = cv2.warpAffine(_incidence(scene, filled), B, (s, s), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        depth = fill_holes(sensor_effects(rng, depth, cfg, focal, principal, incidence))
    x = normaliser.apply(depth, params)
    rects = warp_rects(scene.rects, A)
    inside = (rects[:, 0] >= 0) & (rects[:, 0] < s) & (rects[:, 1] >= 0) & (rects[:, 1] < s)
    if occluder is not None:  # no grasp under an occluder, nor one whose hand would touch it
        inside[inside] = clear_of(rects[inside], occluder)
    owners = _owners(scene, B, s, inside) if cfg.label_pixels == "grasped_object" else None
    maps = rasterise(rects[inside], (s, s), scene.targets[inside], owners=owners)
    weight = np.ones((s, s), np.float32)
    if len(heldout_instances) and scene.instance_mask is not None:
        held = np.isin(scene.instance_mask, np.asarray(list(heldout_instances))).astype(np.uint8)
        if cfg.heldout_margin_px > 0:
            k = 2 * cfg.heldout_margin_px + 1
            held = cv2.dilate(held, np.ones((k, k), np.uint8))
        held = cv2.warpAffine(held, B, (s, s), flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE)
        weight[held.astype(bool)] = 0.0
    if cfg.positive_weight != 1.0:
        weight[maps.quality > 0] *= cfg.positive_weight
    y = maps.stack(width_scale)
    if scene.room is not None:
        y = np.concatenate([y, room_maps(rects[inside], scene.room[inside], (s, s), owners)])
    return Sample(x=x, y=y, weight=weight, rects=rects[inside], occluder=occluder)


def _owners(scene: Scene, B: np.ndarray, s: int, inside: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The crop's instance map (s, s; the scene's instance mask through the crop's warp ``B``, nearest pixel) and the
    instance id of each grasp inside the crop: model/maps.py's ``owners``."""
    import cv2

    if scene.instance_mask is None:
        raise ValueError(f"{scene.folder}: label_pixels 'grasped_object' needs the scene's instance mask; load it with with_mask=True")
    if "instance_ids_f32" not in scene.cache:  # converted once per scene: exact for ids below 2**24; OpenCV warps no int32
        scene.cache["instance_ids_f32"] = scene.instance_mask.astype(np.float32)
    ids = scene.cache["instance_ids_f32"]
    instance_map = cv2.warpAffine(ids, B, (s, s), flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE)
    return instance_map.astype(np.int64), scene.instance_ids[inside]


def room_maps(rects: np.ndarray, room: np.ndarray, shape: tuple[int, int], owners=None) -> np.ndarray:
    """(2, H, W) float32: the room (1 where a grasp with room paints, model/maps.py; where rectangles overlap, room wins)
    and where it is known (1 on every pixel a rectangle paints), from rectangles (N, 5) and their room (N,) of 1 or 0;
    ``owners`` as model/maps.py's ``rasterise`` takes it."""
    painted = rasterise(rects, shape, np.asarray(room, dtype=float) + 1.0, owners=owners).quality  # 0: no grasp, 1: no room, 2: room
    return np.stack([painted > 1.5, painted > 0.5]).astype(np.float32)
