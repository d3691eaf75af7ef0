"""Turning pixel planners into the camera-frame planners the PyBullet benchmark executes.

The same conversion serves every planner: each planned pixel grasp is back-projected
(picking/grasps.py) and, with a hand shape given, made executable against the depth
image (picking/clearance.py): the proposals that fit the hand as planned come first (in
the planner's order), then those that fit after the smallest jaw rotation (none by
default); a proposal whose hand fits nowhere is dropped, and the pads go only as deep as
the fingertips stay above the surfaces seen under them. The opening is the executor's: the planned width plus a margin, at least the full stroke by default.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..common.camera import top_down_grasp_pose
from ..scene.hand_room import TopDownExecution, refine_pixel_grasp
from .clearance import ClearanceConfig, HandShape
from .grasps import to_camera_grasp


@dataclass(frozen=True)
class CameraPlanner:
    """``(depth_m, K, rng, workspace_mask) -> [(T_cam_grasp, opening_m), ...]`` from a pixel planner, best first.

    ``execution``: how deep below the seen surface the pads aim (``grasp_depth_m``) and the opening the executor uses
    and the clearance check assumes (sim/picking/world.py opens the same way). ``hand=None`` (the default): every
    proposal as planned, no clearance check.
    """

    pixel_planner: object
    execution: TopDownExecution = field(default_factory=TopDownExecution)
    name: str = ""
    hand: HandShape | None = None
    clearance: ClearanceConfig = field(default_factory=ClearanceConfig)

    def __call__(self, depth: np.ndarray, K: np.ndarray, rng: np.random.Generator, workspace: np.ndarray | None = None) -> list:
        grasps = list(self.pixel_planner(depth, K, rng, workspace))
        if self.hand is None:
            return self._unchecked(grasps, depth, K)
        K = np.asarray(K, dtype=float)
        as_planned, rotated = [], []
        for grasp in grasps:
            refined = refine_pixel_grasp(
                depth, K, grasp.u, grasp.v, grasp.angle_rad, grasp.width_px, self.hand, self.clearance, self.execution
            )
            if refined is None:  # no valid depth under the proposal, or no room for the hand
                continue
            z_surface, planned, placement = refined
            T = _top_down(K, grasp.u, grasp.v, placement.angle_rad, z_surface + self.execution.grasp_depth_m, placement.depth_m)
            (as_planned if placement.rotation_rad == 0 else rotated).append((T, planned))
        return as_planned + rotated

    def _unchecked(self, grasps, depth, K) -> list:
        proposals = []
        for grasp in grasps:
            try:
                cam = to_camera_grasp(grasp, depth, K, self.execution.grasp_depth_m)
            except ValueError:  # no valid depth under the proposal
                continue
            proposals.append((cam.T_cam_grasp, cam.width_m))
        return proposals


def _top_down(K, u, v, angle_rad, centre_depth_m, depth_m) -> np.ndarray:
    """T_cam_grasp: approach along the optical axis through pixel (u, v) at ``centre_depth_m``, pads at ``depth_m``."""
    T = top_down_grasp_pose(u, v, angle_rad, centre_depth_m, K)
    T[2, 3] = depth_m
    return T
