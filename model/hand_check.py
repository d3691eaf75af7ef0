"""The hand check of ``predict --hand-check``: keep only the grasps the hand can execute in the image.

The same check as the picking benchmark's ``+clearance`` planners (scene/hand_room.py
``refine_pixel_grasp``): the hand comes straight down the camera's optical axis through the
grasp centre; a grasp whose fingers or palm would touch a surface seen in the depth image is
turned by the smallest jaw rotation that clears them, or dropped. The grasps keep the
network's order (the planners put the turned ones last: they check only their top 10 peaks,
this check looks up to ten per grasp asked for, and a turned grasp on an object should still
outrank a weak one that fits as predicted). Rectangles are (N, 5) image pixels (common/rects.py);
depth is z-depth in metres (0 = no reading).
"""

from __future__ import annotations

import numpy as np

from ..scene.hand_room import ClearanceConfig, HandShape, TopDownExecution, refine_pixel_grasp

CANDIDATES_PER_GRASP = 10  # the network's peaks checked for every grasp asked for
NEEDS_INTRINSICS = "the hand check needs the camera intrinsics: without them the hand's size in pixels is unknown"


def executable(
    rects: np.ndarray,
    depth: np.ndarray,
    K: np.ndarray,
    hand: HandShape = HandShape(),
    clearance=ClearanceConfig(),
    limit: int = 0,
    execution: TopDownExecution = TopDownExecution(),
):
    """``(order, rects, hand)``: the indices of the executable rectangles in the network's order (the first ``limit``;
    0: all), their rectangles with the executed angle, and per grasp ``{"rotation_rad", "pad_depth_m", "opening_m"}``.
    ``execution``: the executor's pad depth below the seen surface and its opening (the picking benchmark's by default)."""
    rects = np.asarray(rects, float).reshape(-1, 5)
    order, placements = [], []
    for i, r in enumerate(rects):
        if limit and len(order) == limit:
            break
        refined = refine_pixel_grasp(depth, K, r[0], r[1], r[2], r[3], hand, clearance, execution)
        if refined is not None:
            order.append(i)
            placements.append(refined[2])
    out = rects[order].copy()
    out[:, 2] = [p.angle_rad for p in placements]
    info = [{"rotation_rad": p.rotation_rad, "pad_depth_m": p.depth_m, "opening_m": p.opening_m} for p in placements]
    return order, out, info
