"""Foreground occluders: what stands between a real camera and the carrier, pasted into a training crop.

Real cells show things nearer to the camera than anything in the carrier: a robot link reaching
into the view, the gripper's own fingers under an eye-in-hand camera, a cable duct, a light's
housing. They are the nearest surfaces in view and look nothing like a carrier's contents, so a
network that never saw one takes the nearest surface for the best grasp. An occluder here is a
link (a band with a flat or rounded cross-section, its end square or round) that enters the crop
across its border, alone or as a parallel pair; its surface lies 5 to 35 cm nearer than the
crop's nearest point (at least 5 cm nearer everywhere), tilted along its axis. The sensor model
reads it like the rest of the crop (its edges cast shadows), and no grasp is learned on it or
where the hand would touch it.

Crop pixels (u, v) with the centre of pixel (0, 0) at (0.5, 0.5); depth is the z-depth (m) of the
crop's camera, 0 = no reading; ``focal_px`` the crop's focal length (px).
"""

from __future__ import annotations

import numpy as np

from ..common.rects import corners

NEARER_M = (0.05, 0.35)  # the occluder's surface lies this much nearer than the crop's nearest point
NEAREST_M = 0.15  # never nearer to the camera than this
TILT_PER_CROP_M = 0.15  # most depth change along the link's axis over one crop length
HAND_MARGIN_PX = 3  # a grasp whose hand footprint comes this close to an occluder teaches nothing


def paste_occluder(rng: np.random.Generator, depth: np.ndarray, focal_px: float) -> tuple[np.ndarray, np.ndarray]:
    """``depth`` (S, S) with one occluder pasted in, and the occluder's mask (S, S) bool."""
    import cv2

    s = depth.shape[0]
    side = int(rng.integers(4))
    entry = float(rng.uniform(0.1, 0.9)) * s
    inward = (np.array([0.0, 1.0]), np.array([-1.0, 0.0]), np.array([0.0, -1.0]), np.array([1.0, 0.0]))[side]
    start = (np.array([entry, -0.1 * s]), np.array([1.1 * s, entry]), np.array([entry, 1.1 * s]), np.array([-0.1 * s, entry]))[side]
    turn = float(rng.uniform(-np.radians(50), np.radians(50)))
    axis = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]]) @ inward
    across = np.array([-axis[1], axis[0]])
    reach = float(rng.uniform(0.3, 0.8)) * s  # how far the end comes in from the border
    width = float(rng.uniform(0.12, 0.4)) * s
    links = [0.0] if rng.random() < 0.6 else [-1.0, 1.0]
    gap = width * float(rng.uniform(0.6, 1.5))  # a pair: free space between its two links (the fingers' opening)
    rounded, cylindrical = rng.random() < 0.5, rng.random() < 0.5
    mask = np.zeros((s, s), np.uint8)
    profile = np.zeros((s, s), np.float32)  # 0 on the axis, 1 at the link's sides
    vv, uu = np.mgrid[0:s, 0:s].astype(np.float32) + 0.5
    for sign in links:
        offset = sign * (gap + width) / 2 * across
        # from a crop length behind the entry (so every link reaches in from outside the view) to its end
        a, b = start + offset - axis * s, start + offset + axis * (reach + 0.1 * s)
        band = np.array([a - across * width / 2, b - across * width / 2, b + across * width / 2, a + across * width / 2])
        one = np.zeros((s, s), np.uint8)
        cv2.fillConvexPoly(one, np.round(band * 16).astype(np.int32), 1, lineType=cv2.LINE_8, shift=4)
        if rounded:
            cv2.circle(one, tuple(int(round(c * 16)) for c in b), int(round(width / 2 * 16)), 1, -1, shift=4)
        in_link = one.astype(bool)
        distance = np.abs((uu - a[0]) * across[0] + (vv - a[1]) * across[1]) / (width / 2)
        profile[in_link] = np.minimum(distance[in_link], 1.0)
        mask |= one
    valid = depth[depth > 0]
    nearest = float(valid.min()) if valid.size else 1.0
    top = max(nearest - float(rng.uniform(*NEARER_M)), NEAREST_M)
    along = ((uu - start[0]) * axis[0] + (vv - start[1]) * axis[1]) / s
    z = top + float(rng.uniform(-1, 1)) * TILT_PER_CROP_M * along
    if cylindrical:  # a round link: the sides fall away by up to its radius
        z = z + (width / 2) * top / focal_px * (1 - np.sqrt(np.clip(1 - profile**2, 0.0, 1.0)))
    z = np.clip(z, NEAREST_M, max(nearest - NEARER_M[0], NEAREST_M))  # everywhere nearer than the crop's contents
    inside = mask.astype(bool)
    out = depth.copy()
    out[inside] = np.minimum(z[inside], np.where(depth[inside] > 0, depth[inside], np.inf))
    return out.astype(np.float32), inside


def clear_of(rects: np.ndarray, mask: np.ndarray, margin_px: int = HAND_MARGIN_PX) -> np.ndarray:
    """(N,) bool: rectangles (N, 5) in crop pixels whose hand footprint (the rectangle's corners, edge midpoints and
    centre) stays ``margin_px`` clear of ``mask`` (points outside the crop count as clear)."""
    import cv2

    rects = np.asarray(rects, float).reshape(-1, 5)
    near = cv2.dilate(mask.astype(np.uint8), np.ones((2 * margin_px + 1,) * 2, np.uint8)).astype(bool)
    c = corners(rects)  # (N, 4, 2)
    points = np.concatenate([c, (c + np.roll(c, -1, axis=1)) / 2, rects[:, None, :2]], axis=1)  # (N, 9, 2)
    col, row = np.floor(points[..., 0]).astype(int), np.floor(points[..., 1]).astype(int)
    s_v, s_u = mask.shape
    on = (col >= 0) & (col < s_u) & (row >= 0) & (row < s_v)
    hit = np.zeros(col.shape, bool)
    hit[on] = near[row[on], col[on]]
    return ~hit.any(axis=1)
