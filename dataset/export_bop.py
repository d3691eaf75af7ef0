"""BOP export (scene-wise format of the BOP benchmark, bop_toolkit_lib reads it).

Layout::

    OUT/camera.json                      fx, fy, cx, cy, width, height, depth_scale (first scene)
    OUT/models/obj_000001.ply            library meshes in millimetres (binary PLY with normals)
    OUT/models/models_info.json          diameter, min_x.., size_x.. (mm) per obj_id
    OUT/bingrasp_objects.json            obj_id -> bingrasp object_id and mesh sha256
    OUT/test_targets_bop19.json          instances with visib_fract >= 0.1
    OUT/<split>/<bop scene 000000>/
        scene_camera.json  {im_id: cam_K, depth_scale, cam_R_w2c, cam_t_w2c (mm)}
        scene_gt.json      {im_id: [{obj_id, cam_R_m2c, cam_t_m2c (mm)}]}
        scene_gt_info.json {im_id: [{bbox_obj, bbox_visib, px_count_all, px_count_valid, px_count_visib, visib_fract}]}
        rgb/<im_id>.png  depth/<im_id>.png (uint16, depth_mm = value * depth_scale)
        mask/<im_id>_<gt_id>.png  mask_visib/<im_id>_<gt_id>.png   (uint8, 255 inside)

Up to ``bop_images_per_scene`` bingrasp scenes share one BOP scene (like the PBR
training sets); ``bingrasp_sources.json`` in each BOP scene lists them. Every object
instance with a library model is a GT entry, visible or not, as in BOP.

Definitions follow bop_toolkit's calc_gt_info.py: ``mask`` is the model's silhouette
in the image; ``px_count_all`` counts the silhouette including the part beyond the
image border (3x canvas); ``mask_visib`` is the instance mask of the scene (exact, no
depth tolerance needed); ``px_count_valid`` counts mask pixels with depth > 0;
``visib_fract`` = px_count_visib / px_count_all; bboxes are [x, y, x_max - x_min,
y_max - y_min] from the canvas silhouette and the visible mask (-1s when invisible).
A rerun skips a BOP scene whose sources are unchanged. Models are the library meshes
times ``scale_to_m``: their vertices must be in the object frame that ``T_cam_obj`` poses.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from ..common import mesh_io as meshio
from ..common.atomic import write_bytes_atomic, write_json_atomic, write_text_atomic
from ..common.dataset_layout import ANNOTATION_NAME, DatasetError
from ..common.library import LibraryError
from ..common.png import write_png
from .config import ExportConfig, to_toml
from .export_coco import _place_image
from .raster import bop_bbox, silhouette
from .reader import Dataset, Scene

SOURCES_NAME = "bingrasp_sources.json"


def load_models(dataset: Dataset) -> dict:
    """object_id -> (obj_id, Mesh in metres, library object doc); raises when there is no library."""
    if dataset.library is None:
        raise DatasetError(f"{dataset.root}: BOP needs object models, but the dataset names no grasp library; pass --library PATH")
    models = {}
    for k, (oid, obj) in enumerate(dataset.library_objects.items()):
        try:
            mesh = meshio.load_mesh(dataset.library.mesh_path(obj)).scaled(float(obj["mesh"]["scale_to_m"]))
        except (meshio.MeshError, LibraryError) as err:
            raise DatasetError(f"BOP model of {oid}: {err}") from None
        models[oid] = (k + 1, mesh, obj)
    return models


def write_models(out: Path, models: dict) -> None:
    info, ids = {}, {}
    for oid, (obj_id, mesh, obj) in models.items():
        mm = mesh.scaled(1000.0)
        write_bytes_atomic(out / "models" / f"obj_{obj_id:06d}.ply", meshio.ply_bytes(mm, comment=f"bingrasp object {oid}, millimetres"))
        lo, size = mm.vertices.min(axis=0), mm.extents()
        info[str(obj_id)] = {
            "diameter": meshio.diameter(mm.vertices),
            "min_x": float(lo[0]),
            "min_y": float(lo[1]),
            "min_z": float(lo[2]),
            "size_x": float(size[0]),
            "size_y": float(size[1]),
            "size_z": float(size[2]),
        }
        ids[str(obj_id)] = {"object_id": oid, "mesh_sha256": obj["mesh"].get("sha256")}
    write_json_atomic(out / "models" / "models_info.json", info)
    write_json_atomic(out / "bingrasp_objects.json", ids)


def _sources(scenes: list[Scene]) -> dict:
    return {s.scene_id: hashlib.sha256((s.dir / ANNOTATION_NAME).read_bytes()).hexdigest() for s in scenes}


def gt_info(sil, visib: np.ndarray, depth: np.ndarray) -> dict:
    """The scene_gt_info entry of one instance from its silhouette, visible mask and depth (any unit, 0 = invalid)."""
    mask = sil.in_image()
    extra = visib & ~mask  # visible pixels the silhouette missed at its edge still count
    px_all = int(sil.canvas.sum() + extra.sum())
    px_visib = int(visib.sum())
    full = mask | visib
    ys, xs = np.nonzero(visib)
    bx, by = sil.image_coords()
    ey, ex = np.nonzero(extra)
    return {
        "bbox_obj": bop_bbox(np.concatenate([bx, ex]), np.concatenate([by, ey])) if px_visib else [-1, -1, -1, -1],
        "bbox_visib": bop_bbox(xs, ys),
        "px_count_all": px_all,
        "px_count_valid": int((full & (depth > 0)).sum()),
        "px_count_visib": px_visib,
        "visib_fract": float(px_visib / px_all) if px_all else 0.0,
    }


def _export_image(scene: Scene, im_id: int, folder: Path, models: dict, cfg: ExportConfig):
    depth_m = scene.depth()
    masks = scene.instance_mask()
    counts = np.round(depth_m * 1000.0 / cfg.depth_scale)
    if counts.max() > 65535:
        raise DatasetError(
            f"scene {scene.scene_id}: depth {depth_m.max():.2f} m does not fit 16 bits at depth_scale {cfg.depth_scale}; use --depth-scale {cfg.depth_scale * 2:g} or more"
        )
    write_png(folder / "depth" / f"{im_id:06d}.png", counts.astype(np.uint16))
    rgb = scene.path("rgb")
    _place_image(rgb, folder / "rgb" / f"{im_id:06d}{rgb.suffix}", cfg.link_images)
    K = scene.K
    T_cam_world = np.linalg.inv(scene.T_world_cam)
    camera = {
        "cam_K": K.reshape(-1).tolist(),
        "depth_scale": cfg.depth_scale,
        "cam_R_w2c": T_cam_world[:3, :3].reshape(-1).tolist(),
        "cam_t_w2c": (T_cam_world[:3, 3] * 1000.0).tolist(),
    }
    gts, infos = [], []
    for inst in scene.instances("object"):
        model = models.get(inst.get("object_id"))
        if model is None:
            continue
        obj_id, mesh, _ = model
        T = np.asarray(inst["T_cam_obj"], dtype=float)
        sil = silhouette(mesh.vertices, mesh.faces, T, K, scene.width, scene.height)
        visib = masks == inst["instance_id"]
        gt_id = len(gts)
        write_png(folder / "mask" / f"{im_id:06d}_{gt_id:06d}.png", ((sil.in_image() | visib) * 255).astype(np.uint8))
        write_png(folder / "mask_visib" / f"{im_id:06d}_{gt_id:06d}.png", (visib * 255).astype(np.uint8))
        gts.append(
            {
                "cam_R_m2c": T[:3, :3].reshape(-1).tolist(),
                "cam_t_m2c": (T[:3, 3] * 1000.0).tolist(),
                "obj_id": obj_id,
                "bingrasp_instance_id": int(inst["instance_id"]),
            }
        )
        infos.append(gt_info(sil, visib, depth_m))
    return camera, gts, infos


def export_bop(dataset: Dataset, out: str | Path, cfg: ExportConfig, progress=None) -> dict:
    """Write the BOP export of ``dataset`` under ``out``; returns counts and per-scene errors."""
    out = Path(out).expanduser().resolve()
    models = load_models(dataset)
    write_models(out, models)
    scenes = list(dataset.scenes())
    if not scenes:
        raise DatasetError(f"{dataset.root}: no complete scenes to export")
    errors, skipped, n_images, n_gt, targets = [], 0, 0, 0, []
    chunks = [scenes[k : k + cfg.bop_images_per_scene] for k in range(0, len(scenes), cfg.bop_images_per_scene)]
    for bop_scene, chunk in enumerate(progress(chunks) if progress else chunks):
        folder = out / cfg.bop_split / f"{bop_scene:06d}"
        sources = _sources(chunk)
        sidecar = folder / SOURCES_NAME
        if (folder / "scene_gt_info.json").is_file() and sidecar.is_file() and json.loads(sidecar.read_text())["scenes"] == sources:
            skipped += 1
            gt_all = json.loads((folder / "scene_gt_info.json").read_text())
            gt = json.loads((folder / "scene_gt.json").read_text())
            for im_id, infos in gt_all.items():
                n_images += 1
                n_gt += len(infos)
                targets += _targets(bop_scene, int(im_id), gt[im_id], infos)
            continue
        scene_camera, scene_gt, scene_gt_info, im_of = {}, {}, {}, {}
        errors_before = len(errors)
        for im_id, scene in enumerate(chunk):
            try:
                camera, gts, infos = _export_image(scene, im_id, folder, models, cfg)
            except DatasetError as err:
                errors.append((scene.scene_id, str(err)))
                continue
            key = str(im_id)
            scene_camera[key], scene_gt[key], scene_gt_info[key], im_of[key] = camera, gts, infos, scene.scene_id
            n_images += 1
            n_gt += len(gts)
            targets += _targets(bop_scene, im_id, gts, infos)
        write_json_atomic(folder / "scene_camera.json", scene_camera)
        write_json_atomic(folder / "scene_gt.json", scene_gt)
        write_json_atomic(sidecar, {"scenes": sources if len(errors) == errors_before else {}, "im_id_to_scene": im_of})
        write_json_atomic(folder / "scene_gt_info.json", scene_gt_info)
    first = scenes[0]
    K = first.K
    write_json_atomic(
        out / "camera.json",
        {
            "cx": K[0, 2],
            "cy": K[1, 2],
            "fx": K[0, 0],
            "fy": K[1, 1],
            "width": first.width,
            "height": first.height,
            "depth_scale": cfg.depth_scale,
        },
    )
    write_json_atomic(out / "test_targets_bop19.json", targets)
    write_text_atomic(out / "export_config.toml", to_toml("export", cfg))
    return {
        "images": n_images,
        "gt": n_gt,
        "models": len(models),
        "bop_scenes": len(chunks),
        "skipped_bop_scenes": skipped,
        "errors": errors,
        "path": str(out),
    }


def _targets(bop_scene: int, im_id: int, gts: list, infos: list, min_visib: float = 0.1) -> list:
    counts = {}
    for gt, info in zip(gts, infos):
        if info["visib_fract"] >= min_visib:
            counts[gt["obj_id"]] = counts.get(gt["obj_id"], 0) + 1
    return [{"im_id": im_id, "inst_count": n, "obj_id": obj, "scene_id": bop_scene} for obj, n in sorted(counts.items())]
