"""PyBullet side of the closed-loop picking benchmark (see picking/ for planners and figures).

world.py: the picking world (hand, depth camera, grasp execution) with its classic carrier,
heap and packed rows (their bodies built in bodies.py); plan_view.py: the same world as a view of a scene plan, whose carrier
and layout the scene sampler draws (plan_bins.py maps the held-out objects and modes onto it;
clutter.py builds the plan's packaging and distractors, which are not scored).
A planner reaches this package only as a plain callable
``planner(depth_m, K, rng, workspace_mask) -> list[(T_cam_grasp, width_m)]``, best first; nothing here
imports torch or a network.
"""
