"""Does a top-down grasp's hand fit into the scene seen in a depth image? (numpy only)

Shared by the picking benchmark's ``+clearance`` planners (picking/planning.py) and the
training labels (positives "executable", model/data.py), so both use one hand model.

The hand comes straight down along the camera's optical axis, so every part sweeps the
column above its footprint: a part collides when any surface seen inside its footprint
is nearer to the camera than the part's lowest face once the grasp pose is reached.
Parts, in the grasp frame (origin between the pads, +z the approach, +y the closing
axis; metres): two fingers (pad width along x, from the opening outwards by recess plus
pad thickness along y, from the pad bottom up to the finger base) and the palm (its x
and y size, from the finger base upwards). Depth is the z-depth of the OpenCV camera
frame in metres; 0 or NaN (no reading) counts as free.

:func:`refine` turns a planned grasp (pixel, angle, target depth) into an executable one:
as deep as the fingers may go (at most the target, at least ``min_depth_m`` below the
seen surface), with the jaw rotated by the smallest angle that clears every part.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.camera import pixel_length_to_m
from ..common.rects import wrap_half_pi


def pixel_depth(depth: np.ndarray, u: float, v: float, radius_px: int = 2) -> float:
    """Robust z-depth (m) at pixel (u, v): the median of valid depths in a small window."""
    h, w = depth.shape
    col, row = int(np.clip(np.floor(u), 0, w - 1)), int(np.clip(np.floor(v), 0, h - 1))
    window = depth[max(0, row - radius_px) : row + radius_px + 1, max(0, col - radius_px) : col + radius_px + 1]
    valid = window[np.isfinite(window) & (window > 0)]
    if valid.size == 0:
        raise ValueError(f"no valid depth around pixel ({u:.1f}, {v:.1f})")
    return float(np.median(valid))


@dataclass(frozen=True)
class HandShape:
    """The parts of a parallel-jaw hand that can hit the scene (metres), from a sim GripperSpec."""

    stroke_m: float = 0.08
    finger_width_m: float = 0.021
    finger_thickness_m: float = 0.014  # pad thickness plus the finger body's recess behind it
    pad_half_length_m: float = 0.009  # pad centre (the grasp origin) to the fingertip
    finger_above_m: float = 0.0448  # pad centre to the finger base (the palm's lowest face)
    palm_x_m: float = 0.063
    palm_y_m: float = 0.204

    @classmethod
    def from_gripper(cls, spec) -> HandShape:
        return cls(
            stroke_m=spec.stroke_m,
            finger_width_m=spec.finger_width_m,
            finger_thickness_m=spec.pad_thickness_m + spec.finger_recess_m,
            pad_half_length_m=spec.pad_length_m / 2,
            finger_above_m=spec.finger_length_m - spec.pad_length_m / 2,
            palm_x_m=spec.palm_size_m[0],
            palm_y_m=spec.palm_size_m[1],
        )


@dataclass(frozen=True)
class ClearanceConfig:
    """How planned grasps are made executable (metres, radians)."""

    margin_m: float = 0.004  # free space kept beside every part (sideways)
    clearance_m: float = 0.002  # free space kept under every part once at the grasp pose
    min_depth_m: float = -0.005  # shallowest pad centre below the seen surface still worth closing (-5 mm: 4 mm of pad below it)
    # largest jaw rotation tried to clear the hand (0: only the planner's own angle); picking/planning.py tries every
    # proposal as planned before any rotated one
    max_rotation_rad: float = np.pi / 2
    rotation_step_rad: float = np.pi / 12


@dataclass(frozen=True)
class Placement:
    """An executable grasp found by :func:`refine`: jaw angle (rad), pad-centre camera depth (m), opening (m)."""

    angle_rad: float
    depth_m: float
    opening_m: float
    rotation_rad: float  # the change of jaw angle against the plan


def _local_points(depth, K, u, v, radius_px):
    """Grasp-frame (x, y) of the valid pixels near (u, v) and their depths."""
    h, w = depth.shape
    r0, r1 = max(0, int(v - radius_px)), min(h, int(v + radius_px) + 1)
    c0, c1 = max(0, int(u - radius_px)), min(w, int(u + radius_px) + 1)
    d = depth[r0:r1, c0:c1]
    rows, cols = np.nonzero(np.isfinite(d) & (d > 0))
    z = d[rows, cols].astype(float)
    X = (cols + c0 + 0.5 - K[0, 2]) * z / K[0, 0]
    Y = (rows + r0 + 0.5 - K[1, 2]) * z / K[1, 1]
    return X, Y, z


def deepest_free(
    depth,
    K,
    u,
    v,
    angle_rad,
    opening_m,
    hand: HandShape,
    centre_depth_m: float,
    margin_m: float = 0.004,
    clearance_m: float = 0.002,
    points=None,
) -> float:
    """Largest pad-centre camera depth (m) at which no part of the hand touches a seen surface (inf: nothing below).

    The hand comes down parallel to the optical axis through the point of pixel (u, v) at ``centre_depth_m``.
    """
    K = np.asarray(K, dtype=float)
    X, Y, z = points if points is not None else _local_points(depth, K, u, v, _radius_px(depth, K, hand))
    if z.size == 0:
        return np.inf
    dx = X - (u - K[0, 2]) * centre_depth_m / K[0, 0]
    dy = Y - (v - K[1, 2]) * centre_depth_m / K[1, 1]
    ca, sa = np.cos(angle_rad), np.sin(angle_rad)
    gy = dx * ca + dy * sa  # along the closing axis
    gx = -dx * sa + dy * ca
    m = margin_m
    half = opening_m / 2
    in_finger = (np.abs(gx) < hand.finger_width_m / 2 + m) & (np.abs(gy) > half - m) & (np.abs(gy) < half + hand.finger_thickness_m + m)
    in_palm = (np.abs(gx) < hand.palm_x_m / 2 + m) & (np.abs(gy) < hand.palm_y_m / 2 + m)
    limit = np.inf
    if in_finger.any():  # the fingertips (pad centre + half a pad) must stay above every surface under them
        limit = min(limit, float(z[in_finger].min()) - hand.pad_half_length_m - clearance_m)
    if in_palm.any():  # the palm's lowest face lies finger_above_m above the pad centre
        limit = min(limit, float(z[in_palm].min()) + hand.finger_above_m - clearance_m)
    return limit


def _radius_px(depth, K, hand: HandShape) -> float:
    valid = depth[np.isfinite(depth) & (depth > 0)]
    nearest = float(valid.min()) if valid.size else 1.0
    reach = 0.5 * float(np.hypot(hand.palm_x_m, hand.palm_y_m)) + 0.02
    return reach * float(np.asarray(K)[0, 0]) / max(nearest, 1e-3)


def rotations(config: ClearanceConfig) -> list:
    """Jaw rotations to try, smallest first: 0, +s, -s, +2s, ... up to the limit."""
    out = [0.0]
    k = 1
    while k * config.rotation_step_rad <= config.max_rotation_rad + 1e-9:
        out += [k * config.rotation_step_rad, -k * config.rotation_step_rad]
        k += 1
    return out[:-1] if abs(out[-1]) >= np.pi / 2 - 1e-9 and len(out) > 1 else out  # +90 and -90 are the same jaw


def refine(
    depth,
    K,
    u,
    v,
    angle_rad,
    surface_depth_m,
    target_depth_m,
    openings_m,
    hand: HandShape,
    config: ClearanceConfig = ClearanceConfig(),
    max_rotation_rad: float | None = None,
) -> Placement | None:
    """The executable variant of a planned grasp nearest to the plan, or None.

    ``target_depth_m``: the planned pad-centre depth; the pads go as deep as the hand stays
    clear, but at least ``config.min_depth_m`` beyond ``surface_depth_m``. ``openings_m``:
    jaw openings to try at each rotation, in order of preference.
    """
    K = np.asarray(K, dtype=float)
    points = _local_points(depth, K, u, v, _radius_px(depth, K, hand))
    limit = config.max_rotation_rad if max_rotation_rad is None else max_rotation_rad
    for rot in rotations(config):
        if abs(rot) > limit + 1e-9:
            continue
        angle = wrap_half_pi(angle_rad + rot)
        for opening in openings_m:
            free = deepest_free(depth, K, u, v, angle, opening, hand, target_depth_m, config.margin_m, config.clearance_m, points)
            z = min(target_depth_m, free)
            if z >= surface_depth_m + config.min_depth_m:
                return Placement(angle_rad=angle, depth_m=float(z), opening_m=float(opening), rotation_rad=float(rot))
    return None


@dataclass(frozen=True)
class TopDownExecution:
    """How a top-down executor carries out a planar grasp (metres), as the picking benchmark's hand does.

    The pads go ``grasp_depth_m`` beyond the surface seen at the grasp centre; the jaw opens
    to the planned width plus ``opening_margin_m``, at least ``min_opening_m``, at most the stroke.
    """

    grasp_depth_m: float = 0.025
    opening_margin_m: float = 0.02
    min_opening_m: float = 0.08
    margin_m: float = 0.004
    clearance_m: float = 0.002

    def opening(self, width_m: float, hand: HandShape) -> float:
        return jaw_opening(width_m, hand.stroke_m, self.opening_margin_m, self.min_opening_m)


def jaw_opening(width_m: float, stroke_m: float, margin_m: float, min_opening_m: float) -> float:
    """The jaw opening (m) a top-down executor uses for a planned width: width plus margin, at least ``min_opening_m``,
    at most the stroke (the picking benchmark's hand, sim/picking/world.py, and the checks that assume it)."""
    return min(stroke_m, max(width_m + margin_m, min_opening_m))


def refine_pixel_grasp(
    depth,
    K,
    u,
    v,
    angle_rad,
    width_px,
    hand: HandShape,
    config: ClearanceConfig = ClearanceConfig(),
    execution: TopDownExecution = TopDownExecution(),
) -> tuple[float, float, Placement] | None:
    """A planned pixel grasp made executable (:func:`refine`): ``(surface depth (m), planned opening (m), placement)``, or
    None when no reading lies under it or the hand fits nowhere. The pads aim ``execution.grasp_depth_m`` beyond the
    surface seen at (u, v); the jaw opens as ``execution.opening`` says."""
    try:
        z_surface = pixel_depth(depth, u, v)
    except ValueError:
        return None
    planned = pixel_length_to_m(width_px, angle_rad, z_surface, K)
    openings = [execution.opening(planned, hand)]
    placement = refine(depth, K, u, v, angle_rad, z_surface, z_surface + execution.grasp_depth_m, openings, hand, config)
    return None if placement is None else (z_surface, planned, placement)


def executable_top_down(
    depth,
    K,
    u,
    v,
    angle_rad,
    width_px,
    hand: HandShape = HandShape(),
    execution: TopDownExecution = TopDownExecution(),
    obstacles=None,
) -> bool:
    """Does the hand, coming straight down the optical axis through pixel (u, v) with its closing axis at
    ``angle_rad`` (image, +u towards +v), reach pad depth surface + ``grasp_depth_m`` without touching a
    seen surface? ``width_px``: the planned opening in pixels at the surface depth. ``obstacles``: the
    z-depth of only the surfaces the hand must not touch (0 elsewhere; default ``depth``, every seen surface),
    e.g. the carrier's pixels alone."""
    K = np.asarray(K, dtype=float)
    try:
        surface = pixel_depth(depth, u, v)
    except ValueError:
        return False
    target = surface + execution.grasp_depth_m
    opening = execution.opening(pixel_length_to_m(width_px, angle_rad, surface, K), hand)
    seen = depth if obstacles is None else obstacles
    free = deepest_free(seen, K, u, v, angle_rad, opening, hand, target, execution.margin_m, execution.clearance_m)
    return bool(free >= target)
