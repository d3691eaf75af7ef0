"""Which grasps the library panel lists, in what order (no bpy)."""

from __future__ import annotations


def grasp_visible(quality: float, reachable: bool, reason: str, min_quality: float, reason_filter: str) -> bool:
    """True when a grasp passes the quality floor and the reachability filter.

    ``reason_filter`` is ALL, REACHABLE, REJECTED, or one reason name.
    """
    if quality < min_quality:
        return False
    if reason_filter == "ALL":
        return True
    if reason_filter == "REACHABLE":
        return reachable
    if reason_filter == "REJECTED":
        return not reachable
    return reason == reason_filter


def sort_order(qualities: list, descending: bool = True) -> list:
    """Display positions for items ordered by quality: ``order[i]`` is where item i is shown."""
    ranked = sorted(range(len(qualities)), key=lambda i: qualities[i], reverse=descending)
    order = [0] * len(qualities)
    for position, index in enumerate(ranked):
        order[index] = position
    return order
