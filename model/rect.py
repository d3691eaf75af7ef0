"""Moved to :mod:`bingrasp.common.rects`; kept only until every importer is updated."""

from ..common.rects import ANGLE, CU, CV, JAW, WIDTH, angle_difference, as_rects, corners, from_annotation, intersection_area, iou, to_annotation  # noqa: F401
from ..common.rects import wrap_half_pi as wrap_angle  # noqa: F401
