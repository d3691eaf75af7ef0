"""PyBullet side of the closed-loop picking benchmark (see picking/ for planners and figures).

A planner reaches this package only as a plain callable
``planner(depth_m, K, rng, workspace_mask) -> list[(T_cam_grasp, width_m)]``, best first; nothing here
imports torch or a network.
"""
