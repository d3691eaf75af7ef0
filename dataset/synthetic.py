"""A synthetic bingrasp dataset without Blender: boxes in a tray, rendered by numpy ray casting.

For tests, demos and development of the readers while the Blender generator is not at
hand. It writes the exact layout of common/dataset_layout.py and annotations that pass
``common.schemas.validate(doc, "scene_annotation")``: RGB, z-depth (.npy metres and
16-bit millimetre PNG), instance and class masks (16-bit, with occlusion), 6D poses,
library grasps moved into the scene with a simple reachability check (cone, stroke,
view, wall, neighbours, cover, floor) and their 2D rectangles, plus the SQLite index.

World frame: z up, the tray's inner floor at z = 0 centred on the origin, a 1.2 x 1.0 m
table at z = -0.01 around it (id 0, like the background). The grasp library (boxes,
dataset/synthetic_library.py) is written into ``DATASET/library``.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..common import dataset_index, dataset_layout, frames
from ..common.atomic import write_bytes_atomic, write_json_atomic, write_text_atomic
from ..common.library import GraspLibrary
from ..common.png import write_png
from ..common.rects import project_grasp
from ..common.seeding import derive_int_seed, derive_rng
from .raycast import Box, cast
from .synthetic_library import DEFAULT_BOXES, FINGER_WIDTH_M, STROKE_M, write_box_library

LIBRARY_DIR = "library"
CARRIERS = {"tray_400x300": (0.40, 0.30, 0.12), "tray_300x200": (0.30, 0.20, 0.10)}
WALL_M = 0.01
CONE_RAD = math.radians(45.0)
FINGER_DEPTH_M = 0.01
LIGHT_TYPES = ("AREA", "POINT", "SUN")


@dataclass(frozen=True)
class SyntheticConfig:
    """What the synthetic maker draws from; intervals are [low, high]."""

    scenes: int = 8
    seed: int = 0
    width: int = 320
    height: int = 240
    hfov_deg: float = 55.0
    objects: tuple = (3, 8)
    packaging: tuple = (0, 4)
    camera_distance_m: tuple = (0.55, 0.75)
    camera_tilt_deg: tuple = (0.0, 20.0)

    def __post_init__(self):
        if self.scenes < 1:
            raise ValueError(f"synthetic.scenes = {self.scenes}: must be at least 1")
        if self.width < 16 or self.height < 16:
            raise ValueError(f"synthetic image size {self.width}x{self.height}: at least 16x16")
        for name in ("objects", "packaging", "camera_distance_m", "camera_tilt_deg"):
            lo, hi = getattr(self, name)
            if lo > hi or lo < 0:
                raise ValueError(f"synthetic.{name} = [{lo}, {hi}]: need 0 <= low <= high")
        if not 10.0 <= self.hfov_deg <= 120.0:
            raise ValueError(f"synthetic.hfov_deg = {self.hfov_deg}: use 10 to 120 degrees")


def look_at(eye, target, azimuth: float) -> np.ndarray:
    """T_world_cam (OpenCV) of a camera at ``eye`` looking at ``target``; image x follows ``azimuth``."""
    z = np.asarray(target, float) - np.asarray(eye, float)
    z /= np.linalg.norm(z)
    ref = np.array([-math.sin(azimuth), math.cos(azimuth), 0.0])
    x = np.cross(z, ref)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return frames.make_transform(np.stack([x, y, z], axis=1), eye)


def _rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


_UPRIGHT = [np.eye(3), np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0.0]]), np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]])]


def _random_rotation(rng):
    q = rng.normal(size=4)
    return frames.quat_wxyz_to_matrix(q / np.linalg.norm(q))


def _place(rng, half_world_xy, inner, placed, height_half, tries: int = 30):
    """Position inside the walls on the tray floor, or else on the lowest pile it overlaps (circles)."""
    radius = float(np.linalg.norm(half_world_xy))
    lim = np.maximum(np.asarray(inner[:2]) / 2 - radius, 0.0)
    best = None
    for _ in range(tries):
        xy = rng.uniform(-lim, lim)
        support = max([o["top"] for o in placed if np.linalg.norm(xy - o["xy"]) < 0.8 * (radius + o["radius"])], default=0.0)
        if best is None or support < best[1]:
            best = (xy, support)
        if support == 0.0:
            break
    return best[0], best[1] + height_half, radius


def _world_half_extents(R, half):
    return np.abs(R) @ half


def _light(rng, k):
    warm = rng.uniform(0, 1)
    color = [1.0, 0.85 + 0.15 * (1 - warm), 0.65 + 0.35 * (1 - warm)]
    return {"name": f"light_{k}", "type": str(rng.choice(LIGHT_TYPES)), "power_w": float(rng.uniform(50, 400)),
            "color": [round(c, 4) for c in color], "position": rng.uniform([-0.5, -0.5, 0.8], [0.5, 0.5, 1.5]).round(4).tolist()}


def compose_scene(rng, cfg: SyntheticConfig, library: GraspLibrary, objects: dict):
    """Draw one scene: camera, lights, carrier, instances with poses. Pure numbers, no files."""
    kind = str(rng.choice(sorted(CARRIERS)))
    inner = CARRIERS[kind]
    carrier_color = rng.uniform([0.1, 0.2, 0.5], [0.25, 0.4, 0.9]).round(4).tolist()
    boxes = []
    ix, iy, iz = inner
    carrier_parts = [((0, 0, -WALL_M / 2), (ix / 2 + WALL_M, iy / 2 + WALL_M, WALL_M / 2)),
                     ((ix / 2 + WALL_M / 2, 0, iz / 2), (WALL_M / 2, iy / 2 + WALL_M, iz / 2)),
                     ((-ix / 2 - WALL_M / 2, 0, iz / 2), (WALL_M / 2, iy / 2 + WALL_M, iz / 2)),
                     ((0, iy / 2 + WALL_M / 2, iz / 2), (ix / 2, WALL_M / 2, iz / 2)),
                     ((0, -iy / 2 - WALL_M / 2, iz / 2), (ix / 2, WALL_M / 2, iz / 2))]
    carrier_id = 1
    for centre, half in carrier_parts:
        boxes.append(Box(frames.make_transform(None, centre), np.array(half), carrier_id))
    ids = sorted(objects)
    placed = []
    instances = [{"instance_id": carrier_id, "object_id": None, "category": "carrier", "T_world_obj": np.eye(4)}]
    n_obj = int(rng.integers(cfg.objects[0], cfg.objects[1] + 1))
    n_pack = int(rng.integers(cfg.packaging[0], cfg.packaging[1] + 1))
    for k in range(n_obj + n_pack):
        is_object = k < n_obj
        if is_object:
            oid = str(rng.choice(ids))
            half = np.asarray(objects[oid]["mesh"]["extents_m"]) / 2
            R = _rot_z(rng.uniform(-math.pi, math.pi)) @ _UPRIGHT[int(rng.integers(0, 3))]
        else:
            oid, half = None, np.array([0.015, 0.008, 0.003])
            R = _random_rotation(rng)
        hw = _world_half_extents(R, half)
        xy, z, radius = _place(rng, hw[:2], inner, placed, hw[2])
        T = frames.make_transform(R, [xy[0], xy[1], z])
        iid = len(instances) + 1
        placed.append({"xy": xy, "radius": radius, "top": z + hw[2], "bottom": z - hw[2], "instance_id": iid})
        instances.append({"instance_id": iid, "object_id": oid, "category": "object" if is_object else "packaging", "T_world_obj": T,
                          "half": half, "placed": placed[-1]})
        boxes.append(Box(T, half, iid))
    dist = rng.uniform(*cfg.camera_distance_m)
    tilt = math.radians(rng.uniform(*cfg.camera_tilt_deg))
    az = rng.uniform(-math.pi, math.pi)
    target = np.array([0.0, 0.0, 0.03])
    eye = target + dist * np.array([math.sin(tilt) * math.cos(az), math.sin(tilt) * math.sin(az), math.cos(tilt)])
    T_world_cam = look_at(eye, target, az)
    f = cfg.width / 2 / math.tan(math.radians(cfg.hfov_deg) / 2)
    K = np.array([[f, 0, cfg.width / 2], [0, f, cfg.height / 2], [0, 0, 1.0]])
    lights = [_light(rng, k) for k in range(int(rng.integers(1, 4)))]
    carrier = {"kind": kind, "inner_size_m": list(inner), "wall_m": WALL_M,
               "material": {"name": "pp_plastic", "base_color": carrier_color, "roughness": round(float(rng.uniform(0.3, 0.7)), 3)}}
    packaging = {"kind": "paper_flakes", "count": n_pack, "material": {"name": "kraft_paper", "base_color": [0.75, 0.6, 0.4], "roughness": 0.9}}
    return {"boxes": boxes, "instances": instances, "placed": placed, "T_world_cam": T_world_cam, "K": K, "lights": lights,
            "carrier": carrier, "packaging": packaging, "inner": inner}


def _reachability(g_world, width_m, scene, inst, K, T_cam_world, size):
    """(reachable, reason, blocker) by simple geometric rules in the world frame."""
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
        if other is not me and other["bottom"] >= me["top"] - 1e-3 and np.linalg.norm(other["xy"] - me["xy"]) < 0.8 * (other["radius"] + me["radius"]):
            return False, "target_covered", other["instance_id"]
    if p[2] - FINGER_DEPTH_M < 0.0:
        return False, "blocked_by_floor", None
    inner = scene["inner"]
    for sign in (-1.0, 1.0):
        finger = p + sign * closing * (width_m / 2 + FINGER_DEPTH_M)
        if abs(finger[0]) > inner[0] / 2 or abs(finger[1]) > inner[1] / 2:
            return False, "blocked_by_wall", None
        for other in scene["placed"]:
            if other is not me and other["top"] > p[2] and np.linalg.norm(finger[:2] - other["xy"]) < other["radius"] * 0.7:
                return False, "blocked_by_object", other["instance_id"]
    return True, None, None


def _shade(depth, ids, normals, colors, lights, rng):
    light_dir = np.array([0.3, -0.2, 1.0])
    light_dir /= np.linalg.norm(light_dir)
    lam = np.clip(normals @ light_dir, 0, 1)[..., None]
    base = np.zeros(ids.shape + (3,))
    h, w = ids.shape
    checker = ((np.arange(w)[None, :] // 16 + np.arange(h)[:, None] // 16) % 2)[..., None]
    base[:] = 0.45 + 0.1 * checker
    for iid, col in colors.items():
        base[ids == iid] = col
    tint = np.mean([lt["color"] for lt in lights], axis=0)
    img = base * (0.35 + 0.65 * lam) * tint
    img[depth == 0] = 0.05
    img += rng.normal(0, 0.01, img.shape)
    return (np.clip(img, 0, 1) * 255).round().astype(np.uint8)


def render_scene(scene_dir: Path, index: int, cfg: SyntheticConfig, library: GraspLibrary, objects: dict) -> dict:
    """Compose, render and write one scene; returns its annotation (written last)."""
    rng = derive_rng(cfg.seed, "scene", index)
    sc = compose_scene(rng, cfg, library, objects)
    W, H, K, T_world_cam = cfg.width, cfg.height, sc["K"], sc["T_world_cam"]
    T_cam_world = frames.invert(T_world_cam)
    depth, ids, normals = cast(T_world_cam, K, W, H, sc["boxes"], plane_half=(0.6, 0.5), plane_z=-WALL_M)
    class_names = ["background"] + sorted(objects) + ["packaging", "carrier"]
    class_of = {name: k for k, name in enumerate(class_names)}
    colors = {1: sc["carrier"]["material"]["base_color"]}
    ann_instances = []
    class_mask = np.zeros((H, W), np.uint16)
    for inst in sc["instances"]:
        iid = inst["instance_id"]
        cls = class_of[inst["object_id"]] if inst["category"] == "object" else class_of[inst["category"]]
        class_mask[ids == iid] = cls
        if inst["category"] == "object":
            colors[iid] = objects[inst["object_id"]]["mesh"]["color"]
        elif inst["category"] == "packaging":
            colors[iid] = sc["packaging"]["material"]["base_color"]
        visible = int((ids == iid).sum())
        if inst["category"] == "carrier":
            alone = visible
        else:
            _, alone_ids, _ = cast(T_world_cam, K, W, H, [b for b in sc["boxes"] if b.instance_id == iid])
            alone = int((alone_ids == iid).sum())
        rows, cols = np.nonzero(ids == iid)
        bbox = [int(cols.min()), int(rows.min()), int(cols.max() - cols.min() + 1), int(rows.max() - rows.min() + 1)] if visible else [0, 0, 0, 0]
        ann_instances.append({
            "instance_id": iid, "object_id": inst["object_id"], "category": inst["category"], "class_id": cls,
            "T_cam_obj": (T_cam_world @ inst["T_world_obj"]).tolist(), "T_world_obj": np.asarray(inst["T_world_obj"]).tolist(),
            "bbox": bbox, "visible_pixels": visible, "visible_fraction": float(visible / alone) if alone else 0.0,
        })
    grasps = []
    for inst in sc["instances"]:
        if inst["category"] != "object":
            continue
        for g in objects[inst["object_id"]]["grasps"]:
            g_world = inst["T_world_obj"] @ np.asarray(g["T_obj_grasp"])
            ok, reason, blocker = _reachability(g_world, g["width_m"], sc, inst, K, T_cam_world, (W, H))
            T_cam_grasp = T_cam_world @ g_world
            grasps.append({
                "instance_id": inst["instance_id"], "object_id": inst["object_id"], "grasp_id": g["grasp_id"],
                "T_cam_grasp": T_cam_grasp.tolist(), "width_m": g["width_m"], "quality": g["quality"],
                "success_rate": g["stats"]["success_rate"], "success_interval": [g["stats"]["wilson_low"], g["stats"]["wilson_high"]],
                "reachable": ok, "reason": reason, "blocker_instance_id": blocker, "rect": project_grasp(K, T_cam_grasp, g["width_m"], FINGER_WIDTH_M),
            })
    rgb = _shade(depth, ids, normals, colors, sc["lights"], rng)
    write_png(scene_dir / "rgb.png", rgb)
    buf = io.BytesIO()
    np.save(buf, depth, allow_pickle=False)
    write_bytes_atomic(scene_dir / "depth.npy", buf.getvalue())
    write_png(scene_dir / "depth_mm.png", np.clip(np.round(depth * 1000.0), 0, 65535).astype(np.uint16))
    write_png(scene_dir / "instances.png", ids.astype(np.uint16))
    write_png(scene_dir / "classes.png", class_mask)
    sid = dataset_layout.scene_id(index)
    return {
        "format": dataset_layout.ANNOTATION_FORMAT, "version": "1.0", "scene_id": sid, "scene_index": index,
        "seed": cfg.seed, "scene_seed": derive_int_seed(cfg.seed, "scene", index),
        "versions": {"bingrasp": "0.1.0", "generator": "bingrasp.dataset.synthetic", "format": "1.0"},
        "library": {"path": LIBRARY_DIR, "objects": {oid: objects[oid]["mesh"]["sha256"] for oid in sorted(objects)}},
        "files": {"rgb": "rgb.png", "depth": "depth.npy", "depth_png": "depth_mm.png", "depth_png_scale_m": 0.001,
                  "instance_mask": "instances.png", "class_mask": "classes.png"},
        "camera": {"K": K.tolist(), "width": W, "height": H, "T_world_cam": T_world_cam.tolist(), "preset": "synthetic_pinhole", "clip_m": [0.05, 5.0]},
        "classes": [{"id": k, "name": n} for k, n in enumerate(class_names)],
        "carrier": sc["carrier"], "packaging": sc["packaging"], "lights": sc["lights"],
        "render": {"engine": "numpy_raycast", "samples": 1},
        "instances": ann_instances, "grasps": grasps,
    }


def make_dataset(out: str | Path, cfg: SyntheticConfig, progress=None, validate: bool = False) -> Path:
    """Write a synthetic dataset of ``cfg.scenes`` scenes under ``out``; reruns skip finished scenes."""
    out = Path(out).expanduser().resolve()
    lib_dir = out / LIBRARY_DIR
    if not (lib_dir / "index.json").is_file():
        write_box_library(lib_dir, derive_rng(cfg.seed, "library"), DEFAULT_BOXES, seed=cfg.seed)
    library = GraspLibrary(lib_dir)
    objects = {e.object_id: library.load_object(e.object_id) for e in library.entries()}
    write_json_atomic(out / dataset_layout.DATASET_META, {
        "format": "bingrasp.dataset", "version": "1.0", "seed": cfg.seed, "scene_count": cfg.scenes,
        "library": {"path": LIBRARY_DIR}, "generator": "bingrasp.dataset.synthetic",
    })
    write_text_atomic(out / "config.toml", "[synthetic]\n" + "".join(f"{k} = {_toml(v)}\n" for k, v in cfg.__dict__.items()))
    conn = dataset_index.open_index(out / dataset_layout.INDEX_NAME)
    try:
        indices = range(cfg.scenes)
        for i in progress(indices) if progress else indices:
            scene_dir = out / dataset_layout.SCENES_DIR / dataset_layout.scene_id(i)
            if (scene_dir / dataset_layout.ANNOTATION_NAME).is_file():
                continue
            ann = render_scene(scene_dir, i, cfg, library, objects)
            if validate:
                from ..common.schemas import validate as _validate

                _validate(ann, "scene_annotation", str(scene_dir / dataset_layout.ANNOTATION_NAME))
            write_json_atomic(scene_dir / dataset_layout.ANNOTATION_NAME, ann)
            dataset_index.add_scene(conn, ann, f"{dataset_layout.SCENES_DIR}/{ann['scene_id']}/{dataset_layout.ANNOTATION_NAME}")
    finally:
        conn.close()
    return out


def _toml(value) -> str:
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return repr(value)
