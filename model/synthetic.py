"""A small synthetic bingrasp dataset: boxes and cylinders on a plane, seen from above.

Written in the exact dataset layout (common/dataset_layout.py) and annotation schema
(schemas/scene_annotation.schema.json) that headless/generate.py writes, so model/ can
be developed and tested without Blender. Depth is exact ray casting (numpy); grasps
are top-down parallel-jaw grasps defined in each object's frame, projected like the
generator does (centre = grasp origin, width = distance of the projected fingers).

    python -m bingrasp.model synth OUT --scenes 12 --seed 0
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..common import frames
from ..common.atomic import write_bytes_atomic, write_json_atomic
from ..common.dataset_layout import ANNOTATION_FORMAT, ANNOTATION_NAME, DATASET_META, SCENES_DIR, scene_id
from ..common.png import write_png
from ..common.rects import project_grasp
from ..common.schemas import FORMAT_VERSION, SCENE_ANNOTATION, validate
from ..common.seeding import derive_int_seed, derive_rng

# object_id -> (shape, dims in metres): box (x, y, z) sizes; cylinder (radius, length, "up" | "lying")
OBJECTS = {
    "box_small": ("box", (0.06, 0.04, 0.03)),
    "box_long": ("box", (0.14, 0.04, 0.04)),
    "box_flat": ("box", (0.10, 0.07, 0.02)),
    "cyl_upright": ("cylinder", (0.025, 0.08, "up")),
    "cyl_lying": ("cylinder", (0.02, 0.12, "lying")),
    "cyl_wide": ("cylinder", (0.035, 0.05, "up")),
}
CLASSES = [{"id": 0, "name": "background"}, {"id": 1, "name": "box"}, {"id": 2, "name": "cylinder"}]
JAW_M = 0.02  # Panda finger pad size across the closing axis
STROKE_M = 0.08  # Panda maximum opening


@dataclass(frozen=True)
class SynthConfig:
    """Scene count, image size and camera of a synthetic dataset."""

    scenes: int = 12
    width: int = 640
    height: int = 480
    focal_px: float = 615.0
    camera_height_m: float = 0.75
    max_tilt_rad: float = 0.08
    objects_min: int = 4
    objects_max: int = 7
    seed: int = 0

    def __post_init__(self):
        if self.scenes < 1 or self.width < 16 or self.height < 16 or self.focal_px <= 0:
            raise ValueError(f"synthetic dataset: scenes >= 1, width/height >= 16 and focal_px > 0 needed, got {self}")
        if not 1 <= self.objects_min <= self.objects_max:
            raise ValueError(f"synthetic dataset: need 1 <= objects_min <= objects_max, got {self.objects_min}, {self.objects_max}")


def _rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def _rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def _half_extents(object_id: str) -> np.ndarray:
    """Half sizes (x, y, z) of the object's bounding box in its own frame."""
    shape, dims = OBJECTS[object_id]
    if shape == "box":
        return np.asarray(dims) / 2
    r, length, pose = dims
    return np.array([length / 2, r, r]) if pose == "lying" else np.array([r, r, length / 2])


def _ray_hits(object_id: str, o: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Ray parameter t of the first hit (inf if none) for rays o + t d in the object frame; d (N, 3)."""
    shape, dims = OBJECTS[object_id]
    with np.errstate(divide="ignore", invalid="ignore"):
        if shape == "box":
            h = np.asarray(dims) / 2
            t1, t2 = (-h - o) / d, (h - o) / d
            near = np.nanmax(np.minimum(t1, t2), axis=1)
            far = np.nanmin(np.maximum(t1, t2), axis=1)
            return np.where((near <= far) & (near > 0), near, np.inf)
        r, length, pose = dims
        if pose == "lying":  # axis along x: swap to the z-axis case
            o, d = o[[1, 2, 0]], d[:, [1, 2, 0]]
        hh = length / 2
        a = d[:, 0] ** 2 + d[:, 1] ** 2
        b = 2 * (o[0] * d[:, 0] + o[1] * d[:, 1])
        c = o[0] ** 2 + o[1] ** 2 - r * r
        disc = b * b - 4 * a * c
        t_side = (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a)
        z_side = o[2] + t_side * d[:, 2]
        side_ok = (disc >= 0) & (t_side > 0) & (np.abs(z_side) <= hh)
        best = np.where(side_ok, t_side, np.inf)
        for cap in (-hh, hh):
            t_cap = (cap - o[2]) / d[:, 2]
            x, y = o[0] + t_cap * d[:, 0], o[1] + t_cap * d[:, 1]
            cap_ok = (t_cap > 0) & (x * x + y * y <= r * r)
            best = np.where(cap_ok & (t_cap < best), t_cap, best)
        return best


def _grasp_frames(object_id: str) -> list[tuple[str, np.ndarray, float]]:
    """(grasp_id, T_obj_grasp, width_m): top-down grasps (+z into the object, +y closing)."""
    shape, dims = OBJECTS[object_id]
    down = np.array([[-1.0, 0, 0], [0, 1, 0], [0, 0, -1]])  # columns x, y, z of the grasp in the object frame
    out = []
    if shape == "box":
        sx, sy, sz = dims
        depth = min(0.02, sz / 2)
        for i, x in enumerate(np.linspace(-sx / 2 + JAW_M, sx / 2 - JAW_M, 3)):
            out.append((f"g{len(out):03d}", frames.make_transform(down, [x, 0, sz / 2 - depth]), sy))
        if sx <= STROKE_M:
            for y in np.linspace(-sy / 2 + JAW_M, sy / 2 - JAW_M, 2):
                out.append((f"g{len(out):03d}", frames.make_transform(down @ _rot_z(np.pi / 2), [0, y, sz / 2 - depth]), sx))
        return out
    r, length, pose = dims
    if pose == "up":
        for roll in np.deg2rad(np.arange(0, 180, 30)):
            out.append((f"g{len(out):03d}", frames.make_transform(down @ _rot_z(roll), [0, 0, length / 2 - min(0.02, length / 2)]), 2 * r))
        return out
    for x in np.linspace(-length / 2 + JAW_M, length / 2 - JAW_M, 4):
        out.append((f"g{len(out):03d}", frames.make_transform(down, [x, 0, 0]), 2 * r))
    return out


def _place_objects(rng: np.random.Generator, cfg: SynthConfig, half_view: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """(object_id, T_world_obj) of non-overlapping objects resting on the floor z = 0."""
    ids = sorted(OBJECTS)
    n = int(rng.integers(cfg.objects_min, cfg.objects_max + 1))
    placed: list[tuple[str, np.ndarray, float]] = []
    for _ in range(n * 30):
        if len(placed) == n:
            break
        oid = ids[int(rng.integers(len(ids)))]
        h = _half_extents(oid)
        radius = float(np.hypot(h[0], h[1]))
        xy = rng.uniform(-(half_view - radius - 0.01), half_view - radius - 0.01)
        if any(np.hypot(*(xy - T[:2, 3])) < radius + r2 + 0.03 for _, T, r2 in placed):
            continue
        T = frames.make_transform(_rot_z(float(rng.uniform(-np.pi, np.pi))), [xy[0], xy[1], h[2]])
        placed.append((oid, T, radius))
    return [(oid, T) for oid, T, _ in placed]


def _camera(rng: np.random.Generator, cfg: SynthConfig) -> tuple[np.ndarray, np.ndarray]:
    """(K, T_world_cam): a camera above the floor looking down (OpenCV frame), slightly tilted."""
    K = np.array([[cfg.focal_px, 0, cfg.width / 2], [0, cfg.focal_px, cfg.height / 2], [0, 0, 1.0]])
    R_down = np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]])  # cam x = world x, cam y = -world y, cam z = -world z
    tilt = _rot_x(float(rng.uniform(-cfg.max_tilt_rad, cfg.max_tilt_rad))) @ _rot_y(float(rng.uniform(-cfg.max_tilt_rad, cfg.max_tilt_rad)))
    T = frames.make_transform(tilt @ R_down, [0, 0, cfg.camera_height_m])
    return K, T


def render_scene(rng: np.random.Generator, cfg: SynthConfig) -> dict:
    """Depth (H, W) metres, instance ids (H, W), camera and objects of one random scene."""
    K, T_world_cam = _camera(rng, cfg)
    half_view = np.array([cfg.width, cfg.height]) / 2 / cfg.focal_px * cfg.camera_height_m * 0.85
    objects = _place_objects(rng, cfg, half_view)
    vv, uu = np.mgrid[0 : cfg.height, 0 : cfg.width]
    d_cam = np.stack([(uu.ravel() + 0.5 - K[0, 2]) / K[0, 0], (vv.ravel() + 0.5 - K[1, 2]) / K[1, 1], np.ones(uu.size)], axis=1)
    # floor z = 0: t along d_cam is z-depth because d_cam has unit z
    R, o = T_world_cam[:3, :3], T_world_cam[:3, 3]
    d_world = d_cam @ R.T
    with np.errstate(divide="ignore"):
        t_floor = np.where(d_world[:, 2] < 0, -o[2] / d_world[:, 2], np.inf)
    best, inst = t_floor, np.zeros(uu.size, np.int64)
    for k, (oid, T_world_obj) in enumerate(objects, start=1):
        T_obj_cam = frames.invert(T_world_obj) @ T_world_cam
        t = _ray_hits(oid, T_obj_cam[:3, 3], d_cam @ T_obj_cam[:3, :3].T)
        closer = t < best
        best, inst = np.where(closer, t, best), np.where(closer, k, inst)
    depth = np.where(np.isfinite(best), best, 0).astype(np.float32).reshape(cfg.height, cfg.width)
    return {"K": K, "T_world_cam": T_world_cam, "objects": objects, "depth": depth, "instances": inst.reshape(cfg.height, cfg.width).astype(np.uint16)}


def _blocked(T_world_grasp: np.ndarray, width_m: float, own: int, objects) -> bool:
    """True when a finger (placed 1 cm outside the opening) lands inside a neighbour's footprint."""
    o, y = T_world_grasp[:3, 3], T_world_grasp[:3, 1]
    for k, (oid, T) in enumerate(objects, start=1):
        if k == own:
            continue
        h = _half_extents(oid)
        for sign in (-1, 1):
            p = frames.transform_points(frames.invert(T), (o + sign * y * (width_m / 2 + 0.01))[None])[0]
            if np.all(np.abs(p[:2]) <= h[:2] + 0.005):
                return True
    return False


def scene_annotation(rng: np.random.Generator, cfg: SynthConfig, index: int, scene: dict) -> dict:
    """The schema-valid annotation of a rendered synthetic scene."""
    K, T_world_cam = scene["K"], scene["T_world_cam"]
    T_cam_world = frames.invert(T_world_cam)
    inst_img = scene["instances"]
    instances, grasps = [], []
    for k, (oid, T_world_obj) in enumerate(scene["objects"], start=1):
        mask = inst_img == k
        vs, us = np.nonzero(mask)
        bbox = [float(us.min()), float(vs.min()), float(us.max() - us.min() + 1), float(vs.max() - vs.min() + 1)] if len(us) else [0.0, 0.0, 0.0, 0.0]
        T_cam_obj = T_cam_world @ T_world_obj
        class_id = 1 if OBJECTS[oid][0] == "box" else 2
        instances.append({"instance_id": k, "object_id": oid, "category": "object", "class_id": class_id, "T_cam_obj": T_cam_obj.tolist(),
                          "T_world_obj": T_world_obj.tolist(), "bbox": bbox, "visible_pixels": int(mask.sum()), "visible_fraction": 1.0 if mask.any() else 0.0})
        for gid, T_obj_grasp, width_m in _grasp_frames(oid):
            T_cam_grasp = T_cam_obj @ T_obj_grasp
            rect = project_grasp(K, T_cam_grasp, width_m, JAW_M)
            success = float(np.clip(rng.beta(6, 2), 0, 1))
            u, v = rect["center_px"]
            if not (0 <= u < cfg.width and 0 <= v < cfg.height):
                reason = "out_of_view"
            elif _blocked(T_world_obj @ T_obj_grasp, width_m, k, scene["objects"]):
                reason = "blocked_by_object"
            else:
                reason = None
            lo = max(0.0, success - 0.15)
            grasps.append({"instance_id": k, "object_id": oid, "grasp_id": f"{oid}/{gid}", "T_cam_grasp": T_cam_grasp.tolist(), "width_m": width_m,
                           "quality": lo, "success_rate": success, "success_interval": [lo, min(1.0, success + 0.1)],
                           "reachable": reason is None, "reason": reason, "blocker_instance_id": None, "rect": rect})
    return {
        "format": ANNOTATION_FORMAT, "version": FORMAT_VERSION[SCENE_ANNOTATION], "scene_id": scene_id(index), "scene_index": index,
        "seed": cfg.seed, "scene_seed": derive_int_seed(cfg.seed, "scene", index), "versions": {"generator": "bingrasp.model.synthetic"},
        "files": {"rgb": "rgb.png", "depth": "depth.npy", "depth_png": "depth_mm.png", "depth_png_scale_m": 0.001,
                  "instance_mask": "instances.png", "class_mask": "classes.png"},
        "camera": {"K": K.tolist(), "width": cfg.width, "height": cfg.height, "T_world_cam": T_world_cam.tolist(), "preset": None, "clip_m": [0.05, 5.0]},
        "classes": CLASSES, "instances": instances, "grasps": grasps,
    }


def write_scene(out: Path, cfg: SynthConfig, index: int) -> Path:
    """Render and write scene ``index`` (annotation last, so a half-written scene stays incomplete)."""
    import io

    rng = derive_rng(cfg.seed, "scene", index)
    scene = render_scene(rng, cfg)
    doc = scene_annotation(rng, cfg, index, scene)
    validate(doc, SCENE_ANNOTATION, source=f"synthetic scene {index}")
    folder = out / SCENES_DIR / doc["scene_id"]
    buf = io.BytesIO()
    np.save(buf, scene["depth"], allow_pickle=False)
    write_bytes_atomic(folder / "depth.npy", buf.getvalue())
    write_png(folder / "depth_mm.png", np.clip(np.round(scene["depth"] * 1000), 0, 65535).astype(np.uint16))
    write_png(folder / "instances.png", scene["instances"])
    class_of = np.array([0] + [inst["class_id"] for inst in doc["instances"]], np.uint16)
    write_png(folder / "classes.png", class_of[scene["instances"]])
    d = scene["depth"]
    grey = np.clip(255 * (d.max() - d) / max(float(d.max() - d.min()), 1e-6), 0, 255).astype(np.uint8)
    write_png(folder / "rgb.png", np.repeat(grey[..., None], 3, axis=2))
    write_json_atomic(folder / ANNOTATION_NAME, doc)
    return folder


def make_dataset(out: str | Path, cfg: SynthConfig = SynthConfig(), progress: bool = False) -> Path:
    """Write ``cfg.scenes`` scenes under ``out`` (complete scenes of a rerun are kept)."""
    out = Path(out).expanduser().resolve()
    indices = range(cfg.scenes)
    if progress:
        from tqdm import tqdm

        indices = tqdm(indices, desc="synthetic scenes", unit="scene")
    for i in indices:
        if not (out / SCENES_DIR / scene_id(i) / ANNOTATION_NAME).is_file():
            write_scene(out, cfg, i)
    write_json_atomic(out / DATASET_META, {"format": "bingrasp.dataset", "generator": "bingrasp.model.synthetic", "seed": cfg.seed,
                                           "scenes": cfg.scenes, "config": cfg.__dict__, "objects": {k: [v[0], list(v[1])] for k, v in OBJECTS.items()}})
    return out
