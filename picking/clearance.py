"""The hand clearance check of the ``+clearance`` planners: model/hand_room.py (one hand model for labels and planners)."""

from ..scene.hand_room import ClearanceConfig, HandShape, Placement, deepest_free, refine, rotations

__all__ = ["ClearanceConfig", "HandShape", "Placement", "deepest_free", "refine", "rotations"]
