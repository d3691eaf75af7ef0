"""The rectangle metric of Cornell and Jacquard (numpy only).

A predicted grasp matches a ground-truth rectangle when their closing axes differ by
at most ``max_angle_rad`` (30 degrees) and their IoU exceeds ``min_iou`` (0.25). An
image counts as a success at top-k when any of its k best predictions matches any of
its ground-truth rectangles (Jiang et al. 2011, Lenz et al. 2015, Morrison et al. 2018).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.rects import ANGLE, angle_difference, as_rects, iou


@dataclass(frozen=True)
class MetricConfig:
    """Thresholds of the rectangle metric."""

    max_angle_rad: float = np.deg2rad(30.0)
    min_iou: float = 0.25

    def __post_init__(self):
        if not 0 < self.max_angle_rad <= np.pi / 2:
            raise ValueError(f"max_angle_rad must be in (0, pi/2], got {self.max_angle_rad}")
        if not 0 <= self.min_iou < 1:
            raise ValueError(f"min_iou must be in [0, 1), got {self.min_iou}")


def match_matrix(predicted, ground_truth, config: MetricConfig = MetricConfig()) -> tuple[np.ndarray, np.ndarray]:
    """(matches, ious): boolean and IoU (P, G) arrays of each prediction against each rectangle."""
    pred, gt = as_rects(predicted), as_rects(ground_truth)
    ious = np.zeros((len(pred), len(gt)))
    close = angle_difference(pred[:, None, ANGLE], gt[None, :, ANGLE]) <= config.max_angle_rad + 1e-9
    for i, j in zip(*np.nonzero(close)):
        ious[i, j] = iou(pred[i], gt[j])
    return close & (ious > config.min_iou), ious


def grasp_success(predicted, ground_truth, config: MetricConfig = MetricConfig()) -> np.ndarray:
    """Per prediction (in the given order): does it match any ground-truth rectangle?"""
    pred = as_rects(predicted) if len(predicted) else np.zeros((0, 5))
    if len(ground_truth) == 0 or len(pred) == 0:
        return np.zeros(len(pred), dtype=bool)
    matches, _ = match_matrix(pred, ground_truth, config)
    return matches.any(axis=1)


@dataclass(frozen=True)
class ImageResult:
    """The metric on one image (or one object in an image): which of the ranked predictions matched."""

    key: str
    n_ground_truth: int
    n_predicted: int
    matched: tuple[bool, ...]
    best_iou: float  # the best IoU among prediction/ground-truth pairs whose angles agree

    def success_at(self, k: int) -> bool:
        """Top-k success: one of the first k predictions matches."""
        return any(self.matched[:k])

    @property
    def first_match_rank(self) -> int | None:
        """1-based rank of the first matching prediction, None if none matches."""
        for i, m in enumerate(self.matched):
            if m:
                return i + 1
        return None


def evaluate_image(key: str, predicted, ground_truth, config: MetricConfig = MetricConfig()) -> ImageResult:
    """The metric for one image: ``predicted`` ranked best first (P, 5), ``ground_truth`` (G, 5)."""
    pred = as_rects(predicted) if len(predicted) else np.zeros((0, 5))
    gt = as_rects(ground_truth) if len(ground_truth) else np.zeros((0, 5))
    if len(pred) and len(gt):
        matches, ious = match_matrix(pred, gt, config)
        matched = tuple(bool(m) for m in matches.any(axis=1))
        best = float(ious.max())
    else:
        matched, best = tuple(False for _ in range(len(pred))), 0.0
    return ImageResult(key=key, n_ground_truth=len(gt), n_predicted=len(pred), matched=matched, best_iou=best)


def accuracy(results, k: int = 1) -> float:
    """Fraction of images (with at least one ground-truth rectangle) that succeed at top-k."""
    scored = [r for r in results if r.n_ground_truth > 0]
    if not scored:
        return float("nan")
    return sum(r.success_at(k) for r in scored) / len(scored)


def summary(results, ks=(1, 5)) -> dict:
    """Counts and top-k accuracies of a list of :class:`ImageResult`."""
    scored = [r for r in results if r.n_ground_truth > 0]
    out = {"images": len(scored), "skipped_without_ground_truth": len(results) - len(scored)}
    for k in ks:
        out[f"top{k}"] = accuracy(results, k) if scored else None  # None (JSON null) when nothing was scored
    return out
