"""COCO instance segmentation export (loads in pycocotools, Detectron2, MMDetection).

Layout::

    OUT/annotations.json     images, categories, annotations (RLE masks)
    OUT/images/<scene_id>.png

One category per library object (id 1..N in library order, name = object_id,
supercategory "object"); with ``include_packaging`` one more category "packaging"; a dataset
with distractors (class "distractor" in dataset.json) gets a category "distractor" for them.
Each annotation: ``segmentation`` compressed RLE of the visible mask (from
instances.png), ``area`` its pixel count, ``bbox`` [x, y, width, height] from the mask
(pycocotools' toBbox: width = last column - first column + 1), ``iscrowd`` 0, unique ids
from 1. Extra keys (ignored by COCO tools): ``bingrasp_scene_id``,
``bingrasp_instance_id``, ``object_id``, ``visible_fraction``. Carrier instances are
never exported.
"""

from __future__ import annotations

import datetime
import os
import shutil
from pathlib import Path

import numpy as np
from pycocotools import mask as mask_utils

from ..common.atomic import write_json_atomic, write_text_atomic
from ..common.dataset_layout import DatasetError
from .config import ExportConfig, to_toml
from .reader import Dataset

ANNOTATIONS_NAME = "annotations.json"
IMAGES_DIR = "images"


def encode_mask(mask: np.ndarray) -> dict:
    """COCO compressed RLE (counts as str) of a boolean (H, W) mask."""
    rle = mask_utils.encode(np.asfortranarray(mask.astype(np.uint8)))
    rle["counts"] = rle["counts"].decode("ascii")
    return rle


def _place_image(src: Path, dst: Path, link: bool) -> None:
    if dst.is_file() and dst.stat().st_size == src.stat().st_size:
        return  # a rerun keeps what is there
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = dst.with_name(f".{dst.name}.tmp")
    tmp.unlink(missing_ok=True)
    if link:
        try:
            os.link(src, tmp)
        except OSError:
            shutil.copyfile(src, tmp)
    else:
        shutil.copyfile(src, tmp)
    os.replace(tmp, dst)


def categories(dataset: Dataset, cfg: ExportConfig) -> list[dict]:
    cats = [{"id": k + 1, "name": oid, "supercategory": "object"} for k, oid in enumerate(dataset.object_ids())]
    if cfg.include_packaging:
        cats.append({"id": len(cats) + 1, "name": "packaging", "supercategory": "packaging"})
    if "distractor" in dataset.meta.get("classes", []):
        cats.append({"id": len(cats) + 1, "name": "distractor", "supercategory": "distractor"})
    return cats


def export_coco(dataset: Dataset, out: str | Path, cfg: ExportConfig, progress=None) -> dict:
    """Write the COCO export of ``dataset`` under ``out``; returns counts and per-scene errors."""
    out = Path(out).expanduser().resolve()
    cats = categories(dataset, cfg)
    cat_of = {c["name"]: c["id"] for c in cats}
    images, annotations, errors = [], [], []
    scenes = list(dataset.scenes())
    for scene in progress(scenes) if progress else scenes:
        try:
            masks = scene.instance_mask()
            rgb = scene.path("rgb")
        except DatasetError as err:
            errors.append((scene.scene_id, str(err)))
            continue
        image_id = len(images) + 1
        file_name = f"{scene.scene_id}{rgb.suffix}"
        _place_image(rgb, out / IMAGES_DIR / file_name, cfg.link_images)
        images.append(
            {"id": image_id, "file_name": file_name, "width": scene.width, "height": scene.height, "bingrasp_scene_id": scene.scene_id}
        )
        for inst in scene.instances():
            if inst["category"] == "object":
                cat = cat_of.get(inst.get("object_id"))
            elif inst["category"] == "packaging" and cfg.include_packaging:
                cat = cat_of["packaging"]
            elif inst["category"] == "distractor" and "distractor" in cat_of:
                cat = cat_of["distractor"]
            else:
                continue
            if cat is None:
                errors.append(
                    (scene.scene_id, f"instance {inst['instance_id']}: object {inst.get('object_id')!r} has no category; left out")
                )
                continue
            mask = masks == inst["instance_id"]
            if int(mask.sum()) < cfg.min_visible_px:
                continue
            rle = encode_mask(mask)
            annotations.append(
                {
                    "id": len(annotations) + 1,
                    "image_id": image_id,
                    "category_id": cat,
                    "segmentation": rle,
                    "area": float(mask_utils.area(rle)),
                    "bbox": [float(x) for x in mask_utils.toBbox(rle)],
                    "iscrowd": 0,
                    "bingrasp_scene_id": scene.scene_id,
                    "bingrasp_instance_id": int(inst["instance_id"]),
                    "object_id": inst.get("object_id"),
                    "visible_fraction": float(inst.get("visible_fraction", 1.0)),
                }
            )
    doc = {
        "info": {
            "description": f"bingrasp dataset {dataset.root.name}",
            "version": "1.0",
            "year": datetime.date.today().year,
            "date_created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "contributor": "bingrasp",
            "url": "",
            "seed": dataset.meta.get("seed"),
        },
        "licenses": [],
        "images": images,
        "annotations": annotations,
        "categories": cats,
    }
    write_json_atomic(out / ANNOTATIONS_NAME, doc, indent=None)
    write_text_atomic(out / "export_config.toml", to_toml("export", cfg))
    return {
        "images": len(images),
        "annotations": len(annotations),
        "categories": len(cats),
        "errors": errors,
        "path": str(out / ANNOTATIONS_NAME),
    }
