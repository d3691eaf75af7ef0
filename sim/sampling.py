"""Farthest-point sampling of point sets (deterministic), shared by the skeleton and the hull simplifier."""

from __future__ import annotations

import numpy as np


def farthest_point_indices(points: np.ndarray, k: int, first: int) -> list[int]:
    """Indices of ``k`` points of ``points`` (N, 3) spread by farthest-point sampling from index ``first``."""
    chosen = [int(first)]
    dist = np.linalg.norm(points - points[chosen[0]], axis=1)
    for _ in range(k - 1):
        nxt = int(np.argmax(dist))
        chosen.append(nxt)
        dist = np.minimum(dist, np.linalg.norm(points - points[nxt], axis=1))
    return chosen


def distance_from_mean(points: np.ndarray) -> np.ndarray:
    """Each point's distance from the points' mean."""
    return np.linalg.norm(points - points.mean(axis=0), axis=1)
