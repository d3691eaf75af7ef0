"""The ``executable`` and ``clear_of_carrier`` grasp labels, decided once by the annotator and read by training (numpy only).

A grasp is *executable* when the picking benchmark's top-down hand could carry it out in the
scene as the camera sees it: its approach (+z of the grasp frame) lies within
``max_approach_deg`` of the camera's optical axis, nothing the annotator found blocks it from
above (:data:`NOT_TOP_DOWN`), its rectangle is in the image, and the Panda hand, coming
straight down the optical axis through the rectangle's centre, reaches the pad depth without
touching a seen surface (:func:`bingrasp.scene.hand_room.executable_top_down`). The rule's
parameters are written into the annotation (``labels.executable``), so a reader knows whether
the stored label is the one it asks for.

A grasp is *clear of the carrier* when the same hand, down the same line, touches none of the
carrier's pixels (the walls and the rim; other objects and packaging may be in its way): the
label for a network that learns where a top-down hand fits in the box, with far more positives
than ``executable`` leaves in packed bins.
"""

from __future__ import annotations

import math

import numpy as np

from .hand_room import TopDownExecution, executable_top_down

NOT_TOP_DOWN = ("blocked_by_object", "blocked_by_floor", "target_covered", "out_of_view", "width_out_of_stroke")
DEFAULT_MAX_APPROACH_DEG = 45.0


def is_top_down(grasp: dict, max_approach_deg: float = DEFAULT_MAX_APPROACH_DEG) -> bool:
    """An annotation grasp that a hand coming down the optical axis may take: reachable, or unblocked from above
    with its approach within ``max_approach_deg`` of the camera's +z."""
    if grasp.get("reachable", False):
        return True
    if grasp.get("reason") in NOT_TOP_DOWN:
        return False
    try:
        approach_z = float(grasp["T_cam_grasp"][2][2])  # cos of the angle between grasp +z and camera +z
    except (KeyError, IndexError, TypeError, ValueError):
        return False
    return approach_z >= math.cos(math.radians(max_approach_deg))


def rule(max_approach_deg: float = DEFAULT_MAX_APPROACH_DEG, execution: TopDownExecution = TopDownExecution()) -> dict:
    """The parameters of the label, as written into ``annotation["labels"]["executable"]``."""
    return {
        "max_approach_deg": float(max_approach_deg),
        "grasp_depth_m": float(execution.grasp_depth_m),
        "hand": "panda",
        "executor": "top-down along the optical axis",
    }


def grasp_is_executable(
    grasp: dict,
    depth: np.ndarray,
    K,
    max_approach_deg: float = DEFAULT_MAX_APPROACH_DEG,
    execution: TopDownExecution = TopDownExecution(),
    obstacles: np.ndarray | None = None,
) -> bool:
    """The label of one annotation grasp (``rect`` in pixels) in the scene's z-depth image (m, float32 as stored);
    ``obstacles``: the depth of only the surfaces the hand must miss (default every seen surface)."""
    if not is_top_down(grasp, max_approach_deg):
        return False
    rect = grasp["rect"]
    cu, cv = (float(x) for x in rect["center_px"])
    h, w = depth.shape
    if not (0 <= cu < w and 0 <= cv < h) or float(rect["width_px"]) <= 0:
        return False
    angle, width = float(rect["angle_rad"]), float(rect["width_px"])
    return executable_top_down(depth, K, cu, cv, angle, width, execution=execution, obstacles=obstacles)


def label_executable(
    grasps: list,
    depth: np.ndarray,
    K,
    carrier_pixels: np.ndarray | None = None,
    max_approach_deg: float = DEFAULT_MAX_APPROACH_DEG,
    execution: TopDownExecution = TopDownExecution(),
) -> dict:
    """Set ``executable`` on every grasp record (in place), and ``clear_of_carrier`` when ``carrier_pixels``
    ((H, W) bool: the carrier's pixels) is given; returns the rule for the annotation's ``labels``."""
    depth32 = np.asarray(depth, dtype=np.float32)  # the depth training reads back from depth.npy
    K = np.asarray(K, dtype=float)
    carrier = None if carrier_pixels is None else np.where(np.asarray(carrier_pixels, bool), depth32, np.float32(0))
    for grasp in grasps:
        grasp["executable"] = bool(grasp_is_executable(grasp, depth32, K, max_approach_deg, execution))
        if carrier is not None:
            grasp["clear_of_carrier"] = bool(
                grasp["executable"] or grasp_is_executable(grasp, depth32, K, max_approach_deg, execution, carrier)
            )
    return rule(max_approach_deg, execution)
