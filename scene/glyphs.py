"""Gripper glyphs for the viewport: line segments of a small parallel-jaw symbol (no bpy).

A glyph is drawn in the grasp frame (schemas/grasp_library_object.schema.json): origin
between the finger pads, +z the approach direction, +y the closing axis. It is two
fingers at +-width/2 along y reaching from the pads back to the palm, the palm across
them, and a stem pointing back along -z towards where the hand comes from.
"""

from __future__ import annotations

import numpy as np

from ..common import rejection


def glyph_segments(width_m: float, finger_length_m: float = 0.02, stem_length_m: float = 0.03) -> np.ndarray:
    """(S, 2, 3) segment end points of one glyph in the grasp frame, metres."""
    half = max(float(width_m), 0.004) / 2.0
    palm_z = -finger_length_m
    return np.array(
        [
            [[0.0, -half, 0.0], [0.0, -half, palm_z]],  # finger 1
            [[0.0, half, 0.0], [0.0, half, palm_z]],  # finger 2
            [[0.0, -half, palm_z], [0.0, half, palm_z]],  # palm
            [[0.0, 0.0, palm_z], [0.0, 0.0, palm_z - stem_length_m]],  # stem, towards the hand
        ]
    )


def quality_colour(quality: float) -> tuple:
    """RGBA from red (quality 0) through yellow to green (quality 1)."""
    q = float(np.clip(quality, 0.0, 1.0))
    return (min(1.0, 2.0 * (1.0 - q)), min(1.0, 2.0 * q), 0.1, 1.0)


REASON_COLOURS = {None: rejection.REACHABLE_COLOUR, **{name: r.colour for name, r in rejection.BY_NAME.items()}}


def reason_colour(reason) -> tuple:
    """RGBA for a reachability reason (None = reachable)."""
    return REASON_COLOURS.get(reason, (1.0, 1.0, 1.0, 1.0))


def glyph_batch(T_world_grasps: np.ndarray, widths: np.ndarray, colours: list, highlight: int | None = None):
    """World-space line vertices (V, 3) and per-vertex colours (V, 4) for many glyphs.

    ``T_world_grasps`` is (N, 4, 4); the glyph at index ``highlight`` is drawn white and
    half again as large so the selected grasp stands out.
    """
    positions, vertex_colours = [], []
    for i, (T, width) in enumerate(zip(np.asarray(T_world_grasps), np.asarray(widths))):
        scale = 1.5 if i == highlight else 1.0
        segs = glyph_segments(width) * scale
        pts = segs.reshape(-1, 3) @ T[:3, :3].T + T[:3, 3]
        positions.append(pts)
        colour = (1.0, 1.0, 1.0, 1.0) if i == highlight else colours[i]
        vertex_colours.append(np.tile(colour, (len(pts), 1)))
    if not positions:
        return np.zeros((0, 3)), np.zeros((0, 4))
    return np.concatenate(positions), np.concatenate(vertex_colours)
