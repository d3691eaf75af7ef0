"""Jacquard and Cornell grasp exports (the layouts GG-CNN and GR-ConvNet load).

Angle sign and corner order: see dataset/rects.py. Which grasps go where:

- positive: reachable and quality >= ``positive_min_quality`` (Jacquard grasps, Cornell cpos);
- negative: rejected (any reason) or quality < ``negative_max_quality`` (Cornell cneg only;
  Jacquard has no negatives).

Jacquard layout (``OUT/<scene_id>/``): ``<scene_id>_RGB.png``, ``<scene_id>_perfect_depth.tiff``
(float32 metres), ``<scene_id>_mask.png`` (objects 255), ``<scene_id>_grasps.txt``.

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
from .config import ExportConfig, to_toml
from .export_coco import _place_image
from .rects import Rect, to_cornell_lines, to_jacquard_line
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


def _png(path: Path, image: np.ndarray) -> None:
    ok, buf = cv2.imencode(".png", image)
    if not ok:
        raise OSError(f"{path}: PNG encoding failed")
    write_bytes_atomic(path, buf.tobytes())


def _copy_rgb(scene: Scene, dst: Path, cfg: ExportConfig) -> None:
    src = scene.path("rgb")
    if src.suffix.lower() == ".png":
        _place_image(src, dst, cfg.link_images)
    else:
        _png(dst, cv2.cvtColor(scene.rgb(), cv2.COLOR_RGB2BGR))


def export_jacquard(dataset: Dataset, out: str | Path, cfg: ExportConfig, progress=None) -> dict:
    out = Path(out).expanduser().resolve()
    errors, n_scenes, n_grasps, skipped = [], 0, 0, 0
    scenes = list(dataset.scenes())
    for scene in progress(scenes) if progress else scenes:
        folder = out / scene.scene_id
        grasp_file = folder / f"{scene.scene_id}_grasps.txt"
        pos, _ = split_grasps(scene, cfg)
        if grasp_file.is_file():
            skipped += 1
            n_scenes += 1
            n_grasps += len(pos)
            continue
        try:
            _copy_rgb(scene, folder / f"{scene.scene_id}_RGB.png", cfg)
            _tiff(folder / f"{scene.scene_id}_perfect_depth.tiff", scene.depth())
            ids = {i["instance_id"] for i in scene.instances("object")}
            _png(folder / f"{scene.scene_id}_mask.png", np.isin(scene.instance_mask(), list(ids)).astype(np.uint8) * 255)
        except DatasetError as err:
            errors.append((scene.scene_id, str(err)))
            continue
        write_text_atomic(grasp_file, "".join(to_jacquard_line(r, cfg.decimals) + "\n" for r in pos))
        n_scenes += 1
        n_grasps += len(pos)
    write_text_atomic(out / "export_config.toml", to_toml("export", cfg))
    return {"scenes": n_scenes, "grasps": n_grasps, "skipped": skipped, "errors": errors, "path": str(out)}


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
