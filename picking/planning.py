"""Turning pixel planners into the camera-frame planners the PyBullet benchmark executes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .grasps import to_camera_grasp


@dataclass(frozen=True)
class CameraPlanner:
    """``(depth_m, K, rng, workspace_mask) -> [(T_cam_grasp, width_m), ...]`` from a pixel planner, best first."""

    pixel_planner: object
    grasp_below_surface_m: float = 0.015
    name: str = ""

    def __call__(self, depth: np.ndarray, K: np.ndarray, rng: np.random.Generator, workspace: np.ndarray | None = None) -> list:
        proposals = []
        for grasp in self.pixel_planner(depth, K, rng, workspace):
            try:
                cam = to_camera_grasp(grasp, depth, K, self.grasp_below_surface_m)
            except ValueError:  # no valid depth under the proposal
                continue
            proposals.append((cam.T_cam_grasp, cam.width_m))
        return proposals
