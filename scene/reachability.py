"""Reachability of library grasps in a bin (no bpy): ray sets over the gripper's swept volume, and the verdict.

Grasp frame (library schema): origin midway between the pads, +z the approach (hand
towards object), +y the closing axis. The hand starts at the pre-grasp pose,
``pregrasp_distance`` back along -z, and moves straight to the grasp pose.

Rays (all in the grasp frame, then moved to the world):

* fingers: a grid over each finger's cross-section, cast along +z over the finger's
  swept length (pre-grasp back end to grasp tip);
* gap: a grid between the fingers over the same length, and closing rays across the
  gap from one pad to the other: anything but the target there covers the target;
* palm: a grid over the hand body behind the fingers, along +z over its sweep.

A ray caster is any callable ``cast(origins, dirs, lengths, skip_ids) -> Hits``
(Blender's BVH tree in bl_raycast, or an analytic one in tests). The verdict order
is: width out of stroke, approach outside the cone, out of view, finger sweep
(floor, wall, object), target covered, palm sweep.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common import rejection
from .config import ReachabilityConfig

NO_HIT = -1
GROUND_ID = 0

REASONS = rejection.REASONS  # from the annotation schema


@dataclass(frozen=True)
class Hits:
    """Per ray: hit instance id (NO_HIT, GROUND_ID or an instance id), distance, world normal and point."""

    instance: np.ndarray
    t: np.ndarray
    normal: np.ndarray
    point: np.ndarray


@dataclass(frozen=True)
class Gripper:
    """Gripper geometry in metres (grasp frame axes)."""

    stroke: float
    min_width: float
    opening_margin: float
    finger_width: float
    finger_thickness: float
    finger_length: float
    pad_length: float
    palm: tuple  # x, y, z size; zeros: no palm check
    rays_per_side: int

    @classmethod
    def from_config(cls, cfg: ReachabilityConfig, library_gripper: dict | None = None) -> Gripper:
        stroke, fwidth, pad = cfg.stroke_m, cfg.finger_width_m, cfg.pad_length_m
        if cfg.use_library_gripper and library_gripper:
            stroke = float(library_gripper.get("stroke_m", stroke))
            fwidth = float(library_gripper.get("finger_width_m", fwidth))
            pad = float(library_gripper.get("finger_depth_m", pad))
        return cls(
            stroke,
            cfg.min_width_m,
            cfg.opening_margin_m,
            fwidth,
            cfg.finger_thickness_m,
            max(cfg.finger_length_m, pad),
            pad,
            tuple(cfg.palm_size_m[0]),
            cfg.rays_per_side,
        )

    def opening(self, width):
        return np.minimum(np.asarray(width, dtype=float) + self.opening_margin, self.stroke)


@dataclass(frozen=True)
class Verdict:
    """Per grasp: reachable flag, reason (None when reachable) and the blocking instance id (or None)."""

    reachable: np.ndarray
    reason: list
    blocker: list


def _grid(lo, hi, n):
    return np.linspace(lo, hi, n) if n > 1 else np.array([(lo + hi) / 2])


def _rect_points(x_range, y_range, nx, ny):
    xs, ys = np.meshgrid(_grid(*x_range, nx), _grid(*y_range, ny), indexing="ij")
    return np.column_stack([xs.ravel(), ys.ravel()])


def ray_groups(gripper: Gripper, width: float, pregrasp: float) -> dict:
    """Local rays per group for one grasp width: ``{name: (origins (R,3), dirs (R,3), lengths (R,))}``."""
    n = gripper.rays_per_side
    eps = 1e-4
    opening = float(gripper.opening(width))
    tip = gripper.pad_length / 2
    back = tip - gripper.finger_length
    fx = (-gripper.finger_width / 2 + eps, gripper.finger_width / 2 - eps)
    groups = {}
    # fingers: each a box y in [opening/2, opening/2 + thickness] (mirrored)
    pts = []
    for sign in (-1.0, 1.0):
        inner, outer = sign * (opening / 2 + eps), sign * (opening / 2 + gripper.finger_thickness - eps)
        pts.append(_rect_points(fx, (min(inner, outer), max(inner, outer)), n, n))
    pts = np.vstack(pts)
    z0 = back - pregrasp
    groups["fingers"] = (
        np.column_stack([pts, np.full(len(pts), z0)]),
        np.tile([0.0, 0.0, 1.0], (len(pts), 1)),
        np.full(len(pts), tip - z0),
    )
    # gap column between the fingers, and closing rays pad to pad
    gap = _rect_points(fx, (-opening / 2 + 2 * eps, opening / 2 - 2 * eps), n, n)
    col = (np.column_stack([gap, np.full(len(gap), z0)]), np.tile([0.0, 0.0, 1.0], (len(gap), 1)), np.full(len(gap), tip - z0))
    xz = _rect_points(fx, (-gripper.pad_length / 2 + eps, gripper.pad_length / 2 - eps), n, n)
    close_o = np.column_stack([xz[:, 0], np.full(len(xz), -opening / 2), xz[:, 1]])
    close = (close_o, np.tile([0.0, 1.0, 0.0], (len(xz), 1)), np.full(len(xz), opening))
    groups["gap"] = tuple(np.concatenate([a, b]) for a, b in zip(col, close))
    px, py, pz = gripper.palm
    if px > 0 and py > 0 and pz > 0:
        nx = max(n, int(np.ceil(px / 0.02)) + 1)
        ny = max(n, int(np.ceil(py / 0.02)) + 1)
        pal = _rect_points((-px / 2, px / 2), (-py / 2, py / 2), nx, ny)
        zp = back - pz - pregrasp
        groups["palm"] = (
            np.column_stack([pal, np.full(len(pal), zp)]),
            np.tile([0.0, 0.0, 1.0], (len(pal), 1)),
            np.full(len(pal), back - zp),
        )
    return groups


def approach_angle(T_world_grasp: np.ndarray) -> np.ndarray:
    """Angle (rad) between each grasp's approach (+z) and straight down."""
    z = np.asarray(T_world_grasp)[:, :3, 2]
    return np.arccos(np.clip(-z[:, 2], -1.0, 1.0))


def in_view(K, width, height, T_world_cam, points_world) -> np.ndarray:
    """True where a world point projects inside the image in front of the camera."""
    T_cam_world = np.linalg.inv(T_world_cam)
    p = np.asarray(points_world) @ T_cam_world[:3, :3].T + T_cam_world[:3, 3]
    z = p[:, 2]
    safe = np.where(z > 1e-9, z, 1.0)
    u = (K[0, 0] * p[:, 0] + K[0, 2] * z) / safe
    v = (K[1, 1] * p[:, 1] + K[1, 2] * z) / safe
    return (z > 1e-9) & (u >= 0) & (u < width) & (v >= 0) & (v < height)


class HitClassifier:
    """Turns a hit into a reason: carrier hits are floor when the surface faces up near the inner floor."""

    def __init__(self, categories: dict, carrier_floor_z: float, carrier_id: int = 1, floor_band_m: float = 0.01):
        self.categories = categories  # instance id -> category
        self.floor_z = carrier_floor_z
        self.carrier_id = carrier_id
        self.band = floor_band_m

    def reason(self, inst: int, normal, point) -> tuple:
        if inst == GROUND_ID:
            return "blocked_by_floor", None
        if self.categories.get(inst) == "carrier":
            if abs(normal[2]) > 0.7 and point[2] < self.floor_z + self.band:
                return "blocked_by_floor", None
            return "blocked_by_wall", None
        return "blocked_by_object", int(inst)


def _cast_group(cast, T_world_grasp, widths, target_ids, gripper, pregrasp, name):
    """Cast one ray group for the given grasps; per grasp the nearest hit (instance, normal, point) or None."""
    origins, dirs, lengths, owner = [], [], [], []
    cache = {}
    for k, (T, w) in enumerate(zip(T_world_grasp, widths)):
        key = round(float(gripper.opening(w)), 6)
        if key not in cache:
            cache[key] = ray_groups(gripper, w, pregrasp)
        if name not in cache[key]:
            continue
        o, d, ln = cache[key][name]
        origins.append(o @ T[:3, :3].T + T[:3, 3])
        dirs.append(d @ T[:3, :3].T)
        lengths.append(ln)
        owner.append(np.full(len(o), k))
    result = [None] * len(widths)
    if not origins:
        return result
    origins, dirs, lengths, owner = (np.concatenate(a) for a in (origins, dirs, lengths, owner))
    hits = cast(origins, dirs, lengths, np.asarray(target_ids)[owner])
    hit = hits.instance != NO_HIT
    if not np.any(hit):
        return result
    idx = np.flatnonzero(hit)
    order = idx[np.lexsort((hits.t[idx], owner[idx]))]
    seen = set()
    for r in order:
        k = int(owner[r])
        if k in seen:
            continue
        seen.add(k)
        result[k] = (int(hits.instance[r]), hits.normal[r], hits.point[r])
    return result


def classify_grasps(
    T_world_grasp, widths, target_ids, visible_ids, cast, classifier: HitClassifier, gripper: Gripper, cfg: ReachabilityConfig, camera
) -> Verdict:
    """The verdict for each grasp (world poses (N,4,4), widths (N,), target instance ids (N,))."""
    T_world_grasp = np.asarray(T_world_grasp, dtype=float).reshape(-1, 4, 4)
    widths = np.asarray(widths, dtype=float).reshape(-1)
    target_ids = np.asarray(target_ids, dtype=int).reshape(-1)
    n = len(widths)
    reason = [None] * n
    blocker = [None] * n

    def reject(mask, why):
        for k in np.flatnonzero(mask):
            if reason[k] is None:
                reason[k] = why

    reject((widths > gripper.stroke) | (widths < gripper.min_width), "width_out_of_stroke")
    reject(approach_angle(T_world_grasp) > np.radians(cfg.cone_half_angle_deg) + 1e-9, "approach_outside_cone")
    intr = camera.intrinsics
    seen = in_view(intr.K, intr.width, intr.height, camera.T_world_cam, T_world_grasp[:, :3, 3])
    visible = np.isin(target_ids, np.asarray(sorted(visible_ids), dtype=int))
    reject(~(seen & visible), "out_of_view")
    for name in ("fingers", "gap", "palm"):
        todo = np.array([k for k in range(n) if reason[k] is None], dtype=int)
        if len(todo) == 0:
            break
        found = _cast_group(cast, T_world_grasp[todo], widths[todo], target_ids[todo], gripper, cfg.pregrasp_distance_m, name)
        for k, hit in zip(todo, found):
            if hit is None:
                continue
            inst, normal, point = hit
            reason[k], blocker[k] = classifier.reason(inst, normal, point)
            if name == "gap" and reason[k] == "blocked_by_object":
                reason[k] = "target_covered"  # another body between the jaws or over the grasp
    reachable = np.array([r is None for r in reason], dtype=bool)
    return Verdict(reachable, reason, blocker)
