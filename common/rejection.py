"""Why a grasp was rejected by the reachability check: the one table of reasons.

The names come from the scene annotation schema (``grasps[].reason``); each has a label and
a description for the UI, a one-letter code for the dataset pictures and an RGBA colour for
the viewport glyphs. A reason added to the schema without an entry here fails the tests.
"""

from __future__ import annotations

from dataclasses import dataclass

from .schemas import SCENE_ANNOTATION, load_schema


@dataclass(frozen=True)
class Reason:
    name: str
    label: str
    description: str
    code: str
    colour: tuple


_TABLE = (
    Reason("approach_outside_cone", "Outside Cone", "Approach too far from vertical", "A", (0.6, 0.6, 0.6, 1.0)),
    Reason("blocked_by_object", "Blocked by Object", "Another object is in the fingers' way", "O", (1.0, 0.5, 0.0, 1.0)),
    Reason("blocked_by_wall", "Blocked by Wall", "The carrier wall is in the way", "W", (0.9, 0.1, 0.1, 1.0)),
    Reason("blocked_by_floor", "Blocked by Floor", "The carrier floor is in the way", "F", (0.6, 0.1, 0.6, 1.0)),
    Reason("target_covered", "Target Covered", "The object is covered by another", "C", (0.2, 0.4, 1.0, 1.0)),
    Reason("out_of_view", "Out of View", "The grasp is outside the camera image", "V", (0.3, 0.3, 0.3, 1.0)),
    Reason("width_out_of_stroke", "Out of Stroke", "Opening wider than the gripper's stroke", "S", (1.0, 1.0, 0.0, 1.0)),
)
REACHABLE_COLOUR = (0.1, 0.9, 0.2, 1.0)


def schema_reasons() -> tuple:
    """The rejection reasons the annotation schema allows, in its order (``null`` left out)."""
    enum = load_schema(SCENE_ANNOTATION)["properties"]["grasps"]["items"]["properties"]["reason"]["enum"]
    return tuple(r for r in enum if r is not None)


REASONS = schema_reasons()
BY_NAME = {r.name: r for r in _TABLE}
