"""Scene index ranges: splitting a dataset into tasks, and the range text the templates pass.

A range is half-open, ``(first, end)`` with ``first <= index < end`` (scene indices,
not counts). On the command line and in job templates a range is written the way Open
Job Description writes a contiguous chunk: ``"4-7"`` (both ends included) or ``"8"``.
"""

from __future__ import annotations

from .errors import FarmError


def split_range(first: int, end: int, size: int) -> list[tuple[int, int]]:
    """``[first, end)`` cut into consecutive ranges of at most ``size`` scenes."""
    if size < 1:
        raise FarmError(f"range size {size}: must be at least 1")
    return [(a, min(a + size, end)) for a in range(first, end, size)]


def parse_range(text: str, option: str = "--range") -> tuple[int, int]:
    """``"4-7"`` -> (4, 8); ``"8"`` -> (8, 9). A clear error names ``option`` otherwise."""
    parts = text.strip().split("-")
    try:
        if len(parts) == 1:
            a = b = int(parts[0])
        elif len(parts) == 2:
            a, b = int(parts[0]), int(parts[1])
        else:
            raise ValueError
    except ValueError:
        raise FarmError(f"{option} {text!r}: write FIRST-LAST (both included, e.g. 0-11) or one index (e.g. 8)") from None
    if a < 0 or b < a:
        raise FarmError(f"{option} {text!r}: need 0 <= FIRST <= LAST")
    return a, b + 1


def format_range(first: int, end: int) -> str:
    """(4, 8) -> ``"4-7"``; (8, 9) -> ``"8"``."""
    return str(first) if end - first == 1 else f"{first}-{end - 1}"
