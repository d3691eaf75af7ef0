"""From the network's four raw heads to ranked grasp rectangles (numpy only).

quality and width are smoothed with Gaussians (sigma in pixels), the angle is
``0.5 * atan2(sin 2a, cos 2a)``, the width is scaled back to pixels, and the top-k
local maxima of the quality map at least ``min_distance`` pixels apart become
grasps (cf. Morrison et al. 2018, Sec. V-A; skimage.feature.peak_local_max). A network
with a room head (model/networks.py) ranks by quality times its room (smoothed as the
quality, clipped to [0, 1]) unless ``use_room`` is off; the threshold stays on the quality.
The room is learned on the grasps of objects in a carrier (model/data.py), so by default it ranks
only where the grasps are kept to a given workspace, the carrier's inside (:func:`room_ranking`):
on a whole image it rates any high, free surface (a fixture, the robot's base) as room. Where a
hand check follows (picking ``+clearance``, ``predict --hand-check``) the quality alone ranks.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from ..common.rects import wrap_half_pi


@dataclass(frozen=True)
class PostprocessConfig:
    """Smoothing, peak finding and rectangle size of the predictions."""

    quality_sigma: float = 2.0
    angle_sigma: float = 2.0
    width_sigma: float = 1.0
    min_distance: int = 10
    threshold: float = 0.2
    top_k: int = 5
    jaw_ratio: float = 0.5  # predicted jaw size = jaw_ratio * width (GG-CNN's default) ...
    jaw_px: float = 0.0  # ... unless a fixed finger size in pixels is given
    use_room: bool = True  # a network with a room head: rank by quality times room (False: quality alone)
    room_needs_workspace: bool = True  # ... only where a workspace limits the grasps (False: on a whole image too)

    def __post_init__(self):
        for name in ("quality_sigma", "angle_sigma", "width_sigma", "jaw_ratio", "jaw_px"):
            if getattr(self, name) < 0:
                raise ValueError(f"postprocess {name} must be >= 0, got {getattr(self, name)}")
        if self.min_distance < 1 or self.top_k < 1:
            raise ValueError(f"postprocess min_distance and top_k must be >= 1, got {self.min_distance}, {self.top_k}")


def room_ranking(config: PostprocessConfig, workspace, hand_checked: bool = False) -> PostprocessConfig:
    """``config`` for one image: the room ranks only with a ``workspace`` (a mask, None: none given) unless
    ``room_needs_workspace`` is off, and never where the hand's room is then checked in the depth image itself
    (``hand_checked``: the check decides it exactly, the learned room would only reorder by an estimate of it);
    otherwise grasps rank by quality alone."""
    if config.use_room and (hand_checked or (config.room_needs_workspace and workspace is None)):
        return dataclasses.replace(config, use_room=False)
    return config


def gaussian_kernel(sigma: float) -> np.ndarray:
    """Normalised 1D Gaussian truncated at 4 sigma."""
    radius = max(int(4.0 * sigma + 0.5), 1)
    x = np.arange(-radius, radius + 1, dtype=float)
    k = np.exp(-0.5 * (x / sigma) ** 2)
    return k / k.sum()


def gaussian_filter(image: np.ndarray, sigma: float) -> np.ndarray:
    """Separable Gaussian blur (reflect border) of a 2D array; sigma 0 returns a copy."""
    img = np.asarray(image, dtype=np.float32)
    if sigma <= 0:
        return img.copy()
    k = gaussian_kernel(sigma).astype(np.float32)
    r = len(k) // 2
    out = img
    for axis in (0, 1):
        pad = [(0, 0), (0, 0)]
        pad[axis] = (r, r)
        padded = np.pad(out, pad, mode="symmetric")
        out = sliding_window_view(padded, len(k), axis=axis) @ k
    return out.astype(np.float32)


def maximum_filter(image: np.ndarray, radius: int) -> np.ndarray:
    """Maximum over the (2r+1) x (2r+1) square around each pixel (edges padded with -inf)."""
    out = np.asarray(image, dtype=np.float32)
    for axis in (0, 1):
        pad = [(0, 0), (0, 0)]
        pad[axis] = (radius, radius)
        padded = np.pad(out, pad, mode="constant", constant_values=-np.inf)
        out = sliding_window_view(padded, 2 * radius + 1, axis=axis).max(axis=-1)
    return out


def find_peaks(score: np.ndarray, min_distance: int, threshold: float, k: int, quality: np.ndarray | None = None) -> np.ndarray:
    """(n, 2) int (row, col) of the k best local maxima of ``score`` whose ``quality`` (default: the score) is
    >= threshold, pairwise >= min_distance apart."""
    q = np.asarray(score, dtype=np.float32)
    local = (q >= maximum_filter(q, min_distance)) & ((q if quality is None else quality) >= threshold)
    rows, cols = np.nonzero(local)
    order = np.argsort(-q[rows, cols], kind="stable")
    chosen: list[tuple[int, int]] = []
    for i in order:
        r, c = int(rows[i]), int(cols[i])
        if all(max(abs(r - r2), abs(c - c2)) >= min_distance for r2, c2 in chosen):
            chosen.append((r, c))
            if len(chosen) == k:
                break
    return np.array(chosen, dtype=int).reshape(-1, 2)


@dataclass
class DecodedMaps:
    """Post-processed maps (H, W): quality, angle (rad), width (pixels) and, from a room head, the room in [0, 1]."""

    quality: np.ndarray
    angle: np.ndarray
    width: np.ndarray
    room: np.ndarray | None = None

    def score(self) -> np.ndarray:
        """What grasps are ranked by: the quality, times the room where there is one."""
        return self.quality if self.room is None else self.quality * self.room


def decode_heads(heads, width_scale: float, config: PostprocessConfig = PostprocessConfig()) -> DecodedMaps:
    """:func:`decode` of a network's raw heads stacked (4 or 5, H, W): quality, cos 2a, sin 2a, width (and room)."""
    return decode(*heads[:4], width_scale, config, room_raw=heads[4] if len(heads) > 4 else None)


def decode(
    q_raw, cos_raw, sin_raw, width_raw, width_scale: float, config: PostprocessConfig = PostprocessConfig(), room_raw=None
) -> DecodedMaps:
    """Smoothed quality, angle and width (pixels) from the raw heads (each (H, W)); with ``room_raw`` (and
    ``config.use_room``) the room, smoothed as the quality and clipped to [0, 1]."""
    q = gaussian_filter(q_raw, config.quality_sigma)
    room = np.clip(gaussian_filter(room_raw, config.quality_sigma), 0.0, 1.0) if room_raw is not None and config.use_room else None
    # smooth the double-angle vector (cos 2a, sin 2a), never the wrapped angle itself
    c = gaussian_filter(cos_raw, config.angle_sigma)
    s = gaussian_filter(sin_raw, config.angle_sigma)
    angle = 0.5 * np.arctan2(s, c)
    width = gaussian_filter(np.asarray(width_raw, np.float32) * width_scale, config.width_sigma)
    return DecodedMaps(quality=q, angle=wrap_half_pi(angle).astype(np.float32), width=np.maximum(width, 0).astype(np.float32), room=room)


def grasps_from_maps(
    maps: DecodedMaps, config: PostprocessConfig = PostprocessConfig(), mask: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(rects (n, 5), qualities (n,)) of the top-k peaks of :meth:`DecodedMaps.score`, best first; ``mask`` limits
    where peaks may be."""
    score, quality = (maps.score(), maps.quality) if mask is None else (np.where(mask, m, -np.inf) for m in (maps.score(), maps.quality))
    peaks = find_peaks(score, config.min_distance, config.threshold, config.top_k, quality=quality)
    if len(peaks) == 0:
        return np.zeros((0, 5)), np.zeros(0)
    r, c = peaks[:, 0], peaks[:, 1]
    width = maps.width[r, c].astype(float)
    jaw = np.full_like(width, config.jaw_px) if config.jaw_px > 0 else config.jaw_ratio * width
    rects = np.stack([c + 0.5, r + 0.5, maps.angle[r, c].astype(float), width, jaw], axis=1)
    return rects, maps.quality[r, c].astype(float)


def predict_grasps(q_raw, cos_raw, sin_raw, width_raw, width_scale: float, config: PostprocessConfig = PostprocessConfig(), mask=None):
    """Raw heads to (rects, qualities): :func:`decode` then :func:`grasps_from_maps`."""
    return grasps_from_maps(decode(q_raw, cos_raw, sin_raw, width_raw, width_scale, config), config, mask)
