"""Moved to :mod:`bingrasp.common.rects`; kept only until every importer is updated."""

from ..common.rects import PIXEL_CENTRE_OFFSET, Rect, parse_cornell_text, parse_jacquard_line, to_cornell_lines, to_jacquard_line  # noqa: F401
from ..common.rects import wrap_half_pi as wrap_half_turn  # noqa: F401
