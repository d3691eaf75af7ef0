"""Drawing one synthetic scene (numbers only, no files): carrier or plane, objects, packaging, camera, lights.

World frame: z up. ``tray``: the tray's inner floor at z = 0 centred on the origin, a
1.2 x 1.0 m table at z = -0.01 around it (id 0, like the background), the tray is
instance 1. ``plane``: a floor at z = 0 (id 0) and no carrier. Objects rest on the
floor (boxes on any face, cylinders upright or lying) or, with stacking, on the lowest
pile they overlap; packaging flakes lie anywhere. Reachability is a set of simple
geometric rules (stroke, cone, view, cover, floor, wall, neighbours) in the world frame.
"""

from __future__ import annotations

import math

import numpy as np

from ..common import frames
from . import sampling
from . import synthetic_scene as steer
from .synthetic_library import FINGER_WIDTH_M, STROKE_M
from .synthetic_raycast import Box, Cylinder

CARRIERS = {"tray_400x300": (0.40, 0.30, 0.12), "tray_300x200": (0.30, 0.20, 0.10)}
WALL_M = 0.01
TABLE_HALF_M = (0.6, 0.5)
PLANE_HALF_M = (5.0, 5.0)
CONE_RAD = math.radians(45.0)
FINGER_DEPTH_M = 0.01
LIGHT_TYPES = ("AREA", "POINT", "SUN")
PACKAGING_HALF_M = (0.015, 0.008, 0.003)
PACKAGING_MATERIAL = {"name": "kraft_paper", "base_color": [0.75, 0.6, 0.4], "roughness": 0.9}
# resting orientations: z up; z along -y (x, y, z -> x, z, -y); z along x
_RESTING = [np.eye(3), np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0.0]]), np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]])]


def look_at(eye, target, azimuth: float) -> np.ndarray:
    """T_world_cam (OpenCV) of a camera at ``eye`` looking at ``target``; image x towards ``azimuth`` (from world +x)."""
    return frames.make_transform(sampling.look_at(eye, target, (math.cos(azimuth), math.sin(azimuth), 0.0)), eye)


def _rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _random_rotation(rng):
    q = rng.normal(size=4)
    return frames.quat_wxyz_to_matrix(q / np.linalg.norm(q))


def _place(rng, half_world_xy, region_half, placed, height_half, stacking: bool, tries: int = 30):
    """(xy, z, radius) inside the region on the floor, or else on the lowest pile it overlaps (circles); None if it must not stack."""
    radius = float(np.linalg.norm(half_world_xy))
    lim = np.maximum(np.asarray(region_half) - radius, 0.0)
    factor, gap = (0.8, 0.0) if stacking else (1.0, 0.01)
    best = None
    for _ in range(tries):
        xy = rng.uniform(-lim, lim)
        support = max([o["top"] for o in placed if np.linalg.norm(xy - o["xy"]) < factor * (radius + o["radius"]) + gap], default=0.0)
        if best is None or support < best[1]:
            best = (xy, support)
        if support == 0.0:
            break
    if best[1] > 0.0 and not stacking:
        return None
    return best[0], best[1] + height_half, radius


def _light(rng, k, types=LIGHT_TYPES, power_w=(50, 400)):
    warm = rng.uniform(0, 1)
    color = [1.0, 0.85 + 0.15 * (1 - warm), 0.65 + 0.35 * (1 - warm)]
    return {
        "name": f"light_{k}",
        "type": str(rng.choice(types)),
        "power_w": float(rng.uniform(*power_w)),
        "color": [round(c, 4) for c in color],
        "position": rng.uniform([-0.5, -0.5, 0.8], [0.5, 0.5, 1.5]).round(4).tolist(),
    }


def _tray_parts(inner):
    ix, iy, iz = inner
    return [
        ((0, 0, -WALL_M / 2), (ix / 2 + WALL_M, iy / 2 + WALL_M, WALL_M / 2)),
        ((ix / 2 + WALL_M / 2, 0, iz / 2), (WALL_M / 2, iy / 2 + WALL_M, iz / 2)),
        ((-ix / 2 - WALL_M / 2, 0, iz / 2), (WALL_M / 2, iy / 2 + WALL_M, iz / 2)),
        ((0, iy / 2 + WALL_M / 2, iz / 2), (ix / 2, WALL_M / 2, iz / 2)),
        ((0, -iy / 2 - WALL_M / 2, iz / 2), (ix / 2, WALL_M / 2, iz / 2)),
    ]


def _shape(spec, T, iid):
    if spec is not None and spec.shape == "cylinder":
        return Cylinder(T, spec.radius_m, spec.length_m / 2, iid)
    return Box(T, spec.half if spec is not None else np.array(PACKAGING_HALF_M), iid)


def compose_scene(rng, cfg, specs: dict, scene=None) -> dict:
    """Draw one scene: camera, lights, carrier, instances with poses. ``specs``: object id -> Box/CylinderSpec.

    ``scene``: None or a SceneConfig whose keys listed in scene/synthetic_scene.py replace the synthetic draws."""
    shapes, instances, placed, inner = [], [], [], None
    if cfg.carrier == "tray":
        if scene is None:
            kind = str(rng.choice(sorted(CARRIERS)))
            inner = CARRIERS[kind]
            carrier_color = rng.uniform([0.1, 0.2, 0.5], [0.25, 0.4, 0.9]).round(4).tolist()
        else:
            kind, inner, carrier_color = steer.carrier(rng, scene.carrier, WALL_M)
        for centre, half in _tray_parts(inner):
            shapes.append(Box(frames.make_transform(None, centre), np.array(half), 1))
        instances.append({"instance_id": 1, "object_id": None, "category": "carrier", "T_world_obj": np.eye(4), "spec": None})
        region = np.asarray(inner[:2]) / 2
    else:
        f = cfg.focal(cfg.width)
        region = np.full(2, 0.85 * min(cfg.width, cfg.height) / 2 / f * cfg.camera_distance_m[0])  # in view at any azimuth, nearly
    ids, drawn_ids = sorted(specs), None
    if scene is None:
        n_obj = int(rng.integers(cfg.objects[0], cfg.objects[1] + 1))
        n_pack = int(rng.integers(cfg.packaging[0], cfg.packaging[1] + 1))
    else:
        drawn_ids = steer.object_ids(rng, scene.objects, specs, inner)
        n_obj, n_pack = len(drawn_ids), steer.packaging_count(rng, scene.packaging)
    for k in range(n_obj + n_pack):
        is_object = k < n_obj
        if is_object:
            oid = str(rng.choice(ids)) if drawn_ids is None else drawn_ids[k]
            spec, half = specs[oid], specs[oid].half
            R = _rot_z(rng.uniform(-math.pi, math.pi)) @ _RESTING[int(rng.integers(0, 3))]
        else:
            oid, spec, half = None, None, np.array(PACKAGING_HALF_M)
            R = _random_rotation(rng)
        hw = np.abs(R) @ half  # world half extents (exact for boxes and axis-aligned cylinders)
        spot = _place(rng, hw[:2], region, placed, hw[2], cfg.stacking or not is_object)
        if spot is None:
            continue
        xy, z, radius = spot
        T = frames.make_transform(R, [xy[0], xy[1], z])
        iid = len(instances) + 1
        placed.append({"xy": xy, "radius": radius, "top": z + hw[2], "bottom": z - hw[2], "instance_id": iid})
        instances.append(
            {
                "instance_id": iid,
                "object_id": oid,
                "category": "object" if is_object else "packaging",
                "T_world_obj": T,
                "spec": spec,
                "placed": placed[-1],
            }
        )
        shapes.append(_shape(spec, T, iid))
    target = np.array([0.0, 0.0, 0.03 if cfg.carrier == "tray" else 0.0])
    if scene is None:
        dist = rng.uniform(*cfg.camera_distance_m)
        tilt = math.radians(rng.uniform(*cfg.camera_tilt_deg))
    else:
        dist, tilt = steer.camera(rng, scene.camera, float(target[2]))
    az = rng.uniform(-math.pi, math.pi)
    eye = target + dist * np.array([math.sin(tilt) * math.cos(az), math.sin(tilt) * math.sin(az), math.cos(tilt)])
    count, types, power_w = ((1, 3), LIGHT_TYPES, (50, 400)) if scene is None else steer.lights(scene.lights)
    lights = [_light(rng, k, types, power_w) for k in range(int(rng.integers(count[0], count[1] + 1)))]
    if cfg.carrier == "tray":
        carrier = {
            "kind": kind,
            "inner_size_m": list(inner),
            "wall_m": WALL_M,
            "material": {"name": "pp_plastic", "base_color": carrier_color, "roughness": round(float(rng.uniform(0.3, 0.7)), 3)},
        }
        ground = {"plane_half": TABLE_HALF_M, "plane_z": -WALL_M}
    else:
        carrier = {"kind": "plane"}
        ground = {"plane_half": PLANE_HALF_M, "plane_z": 0.0}
    packaging = {"kind": "paper_flakes", "count": sum(i["category"] == "packaging" for i in instances), "material": PACKAGING_MATERIAL}
    return {
        "shapes": shapes,
        "instances": instances,
        "placed": placed,
        "T_world_cam": look_at(eye, target, az),
        "tilt_rad": tilt,
        "azimuth_rad": az,
        "lights": lights,
        "carrier": carrier,
        "packaging": packaging,
        "inner": inner,
        "ground": ground,
    }


def reachability(g_world, width_m, scene, inst, K, T_cam_world, size):
    """(reachable, reason, blocker) of one grasp by simple geometric rules in the world frame."""
    R, p = g_world[:3, :3], g_world[:3, 3]
    approach, closing = R[:, 2], R[:, 1]
    if width_m > STROKE_M:
        return False, "width_out_of_stroke", None
    if math.acos(np.clip(-approach[2], -1, 1)) > CONE_RAD:
        return False, "approach_outside_cone", None
    uv = frames.project_points(K, frames.transform_points(T_cam_world, p[None]))[0]
    if not (0 <= uv[0] < size[0] and 0 <= uv[1] < size[1]):
        return False, "out_of_view", None
    me = inst["placed"]
    for other in scene["placed"]:
        if (
            other is not me
            and other["bottom"] >= me["top"] - 1e-3
            and np.linalg.norm(other["xy"] - me["xy"]) < 0.8 * (other["radius"] + me["radius"])
        ):
            return False, "target_covered", other["instance_id"]
    if p[2] - FINGER_DEPTH_M < 0.0:
        return False, "blocked_by_floor", None
    inner = scene["inner"]
    for sign in (-1.0, 1.0):
        finger = p + sign * closing * (width_m / 2 + FINGER_DEPTH_M)
        if inner is not None and (abs(finger[0]) > inner[0] / 2 or abs(finger[1]) > inner[1] / 2):
            return False, "blocked_by_wall", None
        for other in scene["placed"]:
            if other is not me and other["top"] > p[2] and np.linalg.norm(finger[:2] - other["xy"]) < other["radius"] * 0.7:
                return False, "blocked_by_object", other["instance_id"]
    return True, None, None


def shade(depth, ids, normals, colors, lights, rng):
    """8-bit RGB: Lambert shading of the base colours under the lights' mean tint, a checker floor, slight noise."""
    light_dir = np.array([0.3, -0.2, 1.0])
    light_dir /= np.linalg.norm(light_dir)
    lam = np.clip(normals @ light_dir, 0, 1)[..., None]
    base = np.zeros(ids.shape + (3,))
    h, w = ids.shape
    checker = ((np.arange(w)[None, :] // 16 + np.arange(h)[:, None] // 16) % 2)[..., None]
    base[:] = 0.45 + 0.1 * checker
    for iid, col in colors.items():
        base[ids == iid] = col
    tint = np.mean([lt["color"] for lt in lights], axis=0) if lights else np.full(3, 0.6)  # no light: the ambient
    img = base * (0.35 + 0.65 * lam) * tint
    img[depth == 0] = 0.05
    img += rng.normal(0, 0.01, img.shape)
    return (np.clip(img, 0, 1) * 255).round().astype(np.uint8)


__all__ = ["CARRIERS", "FINGER_WIDTH_M", "compose_scene", "look_at", "reachability", "shade"]
