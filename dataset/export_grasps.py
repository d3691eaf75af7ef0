"""Jacquard and Cornell grasp exports (the layouts GG-CNN and GR-ConvNet load).

Angle sign and corner order: see dataset/rects.py. Which grasps go where:

- positive: reachable and quality >= ``positive_min_quality`` (Jacquard grasps, Cornell cpos);
- negative: rejected (any reason) or quality < ``negative_max_quality`` (Cornell cneg only;
  Jacquard has no negatives).

Jacquard layout (``OUT/<scene_id>/``): ``<scene_id>_RGB.png``, ``<scene_id>_perfect_depth.tiff``
(float32 metres), ``<scene_id>_mask.png`` (objects 255), ``<scene_id>_grasps.txt``, and
``<scene_id>_crop.json``; a labels-only dataset (no RGB) gets no ``_RGB.png``, counted in the
summary as ``without_rgb`` (GG-CNN trains on depth alone). Jacquard images are 1024 x 1024, and GG-CNN's loader (and those
forked from it) resizes the image to a square and scales the rectangles by
``output_size / 1024``; so every view is a square crop of the camera image around the load
carrier (its box projected with the annotation's camera and carrier pose; the centred square
when there is none), resized to 1024 x 1024 (RGB bilinear, depth and mask nearest), and the
rectangles are moved and scaled with it (grasps centred outside the crop are left out and
counted). The crop JSON records it: a source pixel (u, v) is at ``((u - x) * scale,
(v - y) * scale)`` in the view, ``crop_px = [x, y, side, side]``.

Cornell layout (``OUT/<NN>/``, 100 scenes a folder from pcd0100 as in the original):
``pcd<NNNN>r.png``, ``pcd<NNNN>d.tiff`` (float32 metres, what GG-CNN's generate_cornell_depth
writes), ``pcd<NNNN>cpos.txt``, ``pcd<NNNN>cneg.txt``. ``OUT/bingrasp_scenes.json`` maps
numbers to scene ids. A scene whose grasp file exists is skipped on a rerun.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ..common.atomic import write_bytes_atomic, write_json_atomic, write_text_atomic
from ..common.dataset_layout import DatasetError
from ..common.png import write_png
from ..common.rects import Rect, to_cornell_lines, to_jacquard_line
from .config import ExportConfig, to_toml
from .export_coco import _place_image
from .reader import Dataset, Scene

CORNELL_FIRST = 100


def split_grasps(scene: Scene, cfg: ExportConfig) -> tuple[list[Rect], list[Rect]]:
    """(positives, negatives) rectangles of a scene, in annotation order."""
    pos, neg = [], []
    for g in scene.annotation.get("grasps", []):
        rect = Rect.from_annotation(g["rect"])
        if g.get("reachable") and g["quality"] >= cfg.positive_min_quality:
            pos.append(rect)
        elif not g.get("reachable") or g["quality"] < cfg.negative_max_quality:
            neg.append(rect)
    return pos, neg


def _tiff(path: Path, depth: np.ndarray) -> None:
    ok, buf = cv2.imencode(".tiff", depth.astype(np.float32))
    if not ok:
        raise OSError(f"{path}: TIFF encoding failed")
    write_bytes_atomic(path, buf.tobytes())


def _copy_rgb(scene: Scene, dst: Path, cfg: ExportConfig) -> None:
    src = scene.path("rgb")
    if src.suffix.lower() == ".png":
        _place_image(src, dst, cfg.link_images)
    else:
        write_png(dst, scene.rgb())


JACQUARD_SIZE = 1024  # pixels, the side of every Jacquard view
CROP_FORMAT = "bingrasp.jacquard_crop"


def carrier_box(annotation: dict):
    """(8, 3) corners of the load carrier's box in its own frame (metres), or None without one."""
    c = annotation.get("carrier") or {}
    if all(k in c for k in ("length_m", "width_m", "height_m")):  # scene/: outer bottom at z = 0, centred
        hx, hy, z0, z1 = c["length_m"] / 2, c["width_m"] / 2, 0.0, c["height_m"]
    elif "inner_size_m" in c:  # the synthetic tray: inner floor at z = 0
        wall = float(c.get("wall_m", 0.0))
        hx, hy, z0, z1 = c["inner_size_m"][0] / 2 + wall, c["inner_size_m"][1] / 2 + wall, -wall, c["inner_size_m"][2]
    else:
        return None
    return np.array([[x, y, z] for x in (-hx, hx) for y in (-hy, hy) for z in (z0, z1)], dtype=float)


def square_crop(annotation: dict, min_side_px: int = 16) -> tuple[list[int], str]:
    """([x, y, side, side] in source pixels, "carrier" or "centre"): the square view of a scene.

    The bounding box of the carrier's projected corners, made square around its centre
    (at most the image's short side) and shifted to lie inside the image.
    """
    cam = annotation["camera"]
    w, h = int(cam["width"]), int(cam["height"])
    box = carrier_box(annotation)
    carrier = next((i for i in annotation.get("instances", []) if i.get("category") == "carrier" and "T_cam_obj" in i), None)
    source, centre, side = "centre", (w / 2, h / 2), min(w, h)
    if box is not None and carrier is not None:
        T = np.asarray(carrier["T_cam_obj"], dtype=float)
        pts = box @ T[:3, :3].T + T[:3, 3]
        pts = pts[pts[:, 2] > 1e-6]
        if len(pts):
            uv = (pts[:, :2] / pts[:, 2:3]) @ np.asarray(cam["K"], dtype=float)[:2, :2].T + np.asarray(cam["K"], dtype=float)[:2, 2]
            lo, hi = np.clip(uv.min(axis=0), 0, [w, h]), np.clip(uv.max(axis=0), 0, [w, h])
            size = float(np.max(hi - lo))
            if size >= min_side_px:
                source, centre, side = "carrier", tuple((lo + hi) / 2), min(w, h, int(np.ceil(size)))
    x = int(np.clip(round(centre[0] - side / 2), 0, w - side))
    y = int(np.clip(round(centre[1] - side / 2), 0, h - side))
    return [x, y, side, side], source


def crop_rect(rect: Rect, crop: list[int], size: int = JACQUARD_SIZE) -> Rect | None:
    """``rect`` (source pixels) in the square view ``crop`` resized to ``size``; None when its centre is outside."""
    x, y, side, _ = crop
    s = size / side
    u, v = (rect.u - x) * s, (rect.v - y) * s
    if not (0 <= u < size and 0 <= v < size):
        return None
    return Rect(u, v, rect.angle_rad, rect.width_px * s, rect.jaw_px * s)


def _square(image: np.ndarray, crop: list[int], nearest: bool, size: int = JACQUARD_SIZE) -> np.ndarray:
    x, y, side, _ = crop
    part = np.ascontiguousarray(image[y : y + side, x : x + side])
    interpolation = cv2.INTER_NEAREST if nearest else (cv2.INTER_AREA if side > size else cv2.INTER_LINEAR)
    return cv2.resize(part, (size, size), interpolation=interpolation)


def export_jacquard(dataset: Dataset, out: str | Path, cfg: ExportConfig, progress=None) -> dict:
    """Jacquard views: 1024 x 1024 square crops of the carrier, rectangles moved with them (see the module doc)."""
    out = Path(out).expanduser().resolve()
    errors, n_scenes, n_grasps, n_outside, skipped, n_without_rgb = [], 0, 0, 0, 0, 0
    scenes = list(dataset.scenes())
    for scene in progress(scenes) if progress else scenes:
        folder = out / scene.scene_id
        grasp_file = folder / f"{scene.scene_id}_grasps.txt"
        crop_file = folder / f"{scene.scene_id}_crop.json"
        crop, source = square_crop(scene.annotation)
        moved = [crop_rect(r, crop) for r in split_grasps(scene, cfg)[0]]
        pos = [r for r in moved if r is not None]
        if grasp_file.is_file() and crop_file.is_file():  # the grasp file is written last: the scene is complete
            skipped += 1
            n_scenes, n_grasps, n_outside = n_scenes + 1, n_grasps + len(pos), n_outside + len(moved) - len(pos)
            continue
        try:
            rgb = scene.rgb() if scene.annotation.get("files", {}).get("rgb") else None  # a labels-only dataset: depth, mask, grasps
            depth = scene.depth()
            ids = {i["instance_id"] for i in scene.instances("object")}
            mask = np.isin(scene.instance_mask(), list(ids)).astype(np.uint8) * 255
        except DatasetError as err:
            errors.append((scene.scene_id, str(err)))
            continue
        if rgb is not None:
            write_png(folder / f"{scene.scene_id}_RGB.png", _square(rgb, crop, nearest=False))
        else:
            n_without_rgb += 1
        _tiff(folder / f"{scene.scene_id}_perfect_depth.tiff", _square(depth, crop, nearest=True))
        write_png(folder / f"{scene.scene_id}_mask.png", _square(mask, crop, nearest=True))
        write_json_atomic(
            crop_file,
            {
                "format": CROP_FORMAT,
                "version": "1.0",
                "scene_id": scene.scene_id,
                "source_size_px": [scene.width, scene.height],
                "crop_px": crop,
                "size_px": JACQUARD_SIZE,
                "scale": JACQUARD_SIZE / crop[2],
                "from": source,
                "grasps_kept": len(pos),
                "grasps_outside": len(moved) - len(pos),
            },
        )
        write_text_atomic(grasp_file, "".join(to_jacquard_line(r, cfg.decimals) + "\n" for r in pos))
        n_scenes, n_grasps, n_outside = n_scenes + 1, n_grasps + len(pos), n_outside + len(moved) - len(pos)
    write_text_atomic(out / "export_config.toml", to_toml("export", cfg))
    return {
        "scenes": n_scenes,
        "grasps": n_grasps,
        "grasps_outside_crop": n_outside,
        "without_rgb": n_without_rgb,
        "skipped": skipped,
        "errors": errors,
        "path": str(out),
    }


def cornell_name(k: int) -> tuple[str, str]:
    """(folder, stem) of the k-th exported scene: ('01', 'pcd0100') for k = 0."""
    number = CORNELL_FIRST + k
    return f"{number // 100:02d}", f"pcd{number:04d}"


def export_cornell(dataset: Dataset, out: str | Path, cfg: ExportConfig, progress=None) -> dict:
    out = Path(out).expanduser().resolve()
    errors, mapping, n_pos, n_neg, skipped = [], {}, 0, 0, 0
    scenes = list(dataset.scenes())
    for k, scene in enumerate(progress(scenes) if progress else scenes):
        folder_name, stem = cornell_name(k)
        folder = out / folder_name
        pos, neg = split_grasps(scene, cfg)
        mapping[stem] = scene.scene_id
        n_pos, n_neg = n_pos + len(pos), n_neg + len(neg)
        if (folder / f"{stem}cpos.txt").is_file() and (folder / f"{stem}cneg.txt").is_file():
            skipped += 1
            continue
        try:
            _copy_rgb(scene, folder / f"{stem}r.png", cfg)
            _tiff(folder / f"{stem}d.tiff", scene.depth())
        except DatasetError as err:
            errors.append((scene.scene_id, str(err)))
            mapping.pop(stem)
            continue
        write_text_atomic(folder / f"{stem}cneg.txt", "".join(line + "\n" for r in neg for line in to_cornell_lines(r, cfg.decimals)))
        write_text_atomic(folder / f"{stem}cpos.txt", "".join(line + "\n" for r in pos for line in to_cornell_lines(r, cfg.decimals)))
    write_json_atomic(out / "bingrasp_scenes.json", mapping)
    write_text_atomic(out / "export_config.toml", to_toml("export", cfg))
    return {"scenes": len(mapping), "positives": n_pos, "negatives": n_neg, "skipped": skipped, "errors": errors, "path": str(out)}
