"""Evaluation with the rectangle metric, image-wise and object-wise (numpy; the network is a callable).

Image-wise: each scene's top-k predictions over the whole image against all its
ground-truth rectangles. Object-wise: for each instance of a held-out object, the
top-k predictions inside its (grown) instance mask (no quality threshold: the
object is already chosen) against that instance's rectangles. Writes a per-image CSV table, a summary JSON and overlay pictures.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..common.atomic import write_json_atomic, write_text_atomic
from ..common.dataset_layout import DatasetError
from .data import SceneCache
from .depth_io import Normaliser
from .metric import ImageResult, MetricConfig, evaluate_image, summary
from .postprocess import PostprocessConfig, decode_heads, grasps_from_maps, room_ranking

log = logging.getLogger(__name__)


@dataclass
class EvalResult:
    """Image-wise and object-wise results, and one table row per evaluated image or object."""

    image_wise: list[ImageResult] = field(default_factory=list)
    object_wise: list[ImageResult] = field(default_factory=list)
    rows: list[dict] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)

    def summary(self, ks=(1, 5)) -> dict:
        return {"image_wise": summary(self.image_wise, ks), "object_wise": summary(self.object_wise, ks), "failed_scenes": self.failed}


def _grown(mask: np.ndarray, margin: int) -> np.ndarray:
    import cv2

    if margin <= 0:
        return mask
    k = 2 * margin + 1
    return cv2.dilate(mask.astype(np.uint8), np.ones((k, k), np.uint8)).astype(bool)


def evaluate_scenes(
    predict,
    cache: SceneCache,
    scene_ids,
    *,
    normaliser: Normaliser,
    width_scale: float,
    heldout_objects=(),
    post: PostprocessConfig = PostprocessConfig(),
    metric: MetricConfig = MetricConfig(),
    image_wise: bool = True,
    object_margin_px: int = 5,
    overlay_dir: Path | None = None,
    max_overlays: int = 0,
    progress: bool = False,
) -> EvalResult:
    """Evaluate ``predict`` (normalised depth (H, W) -> heads (1, 4, H, W)) on ``scene_ids`` (whole images, no workspace:
    a room head's room ranks only where the postprocess says it may without one)."""
    post = room_ranking(post, None)
    result = EvalResult()
    ids = list(scene_ids)
    if progress:
        from tqdm import tqdm

        ids = tqdm(ids, desc="evaluate", unit="scene")
    for n, sid in enumerate(ids):
        try:
            scene = cache.get(sid)
        except DatasetError as err:
            log.warning("skipping scene %s: %s", sid, err)
            result.failed.append(sid)
            continue
        heads = predict(normaliser(scene.depth))[0]
        maps = decode_heads(heads, width_scale, post)
        pred, qual = grasps_from_maps(maps, post)
        if image_wise:
            res = evaluate_image(sid, pred, scene.rects, metric)
            result.image_wise.append(res)
            result.rows.append(_row("image", sid, "", res, qual))
            if overlay_dir is not None and n < max_overlays:
                from .overlay import grasp_overlay, write_overlay

                write_overlay(Path(overlay_dir) / f"{sid}.png", grasp_overlay(scene.depth, pred, res.matched, scene.rects, maps.quality))
        for inst in scene.instances_of(heldout_objects):
            keep = scene.instance_ids == inst
            if not keep.any() or scene.instance_mask is None:
                continue
            mask = _grown(scene.instance_mask == inst, object_margin_px)
            # the robot has chosen this object: its best peaks count whatever their quality
            opred, oqual = grasps_from_maps(maps, dataclasses.replace(post, threshold=0.0), mask=mask)
            key = f"{sid}/{inst}"
            res = evaluate_image(key, opred, scene.rects[keep], metric)
            result.object_wise.append(res)
            result.rows.append(_row("object", sid, scene.instance_objects.get(inst, ""), res, oqual))
    return result


def _row(kind: str, sid: str, object_id: str, res: ImageResult, qual) -> dict:
    return {
        "kind": kind,
        "key": res.key,
        "scene_id": sid,
        "object_id": object_id,
        "ground_truth": res.n_ground_truth,
        "predicted": res.n_predicted,
        "top1": int(res.success_at(1)),
        "topk": int(any(res.matched)),
        "first_match_rank": res.first_match_rank or "",
        "best_iou_angle_ok": round(res.best_iou, 4),
        "best_quality": round(float(qual[0]), 4) if len(qual) else "",
    }


def write_report(folder: str | Path, result: EvalResult, meta: dict, ks=(1, 5)) -> dict:
    """Write ``per_image.csv`` and ``summary.json`` into ``folder``; returns the summary."""
    folder = Path(folder)
    buf = io.StringIO()
    names = [
        "kind",
        "key",
        "scene_id",
        "object_id",
        "ground_truth",
        "predicted",
        "top1",
        "topk",
        "first_match_rank",
        "best_iou_angle_ok",
        "best_quality",
    ]
    writer = csv.DictWriter(buf, fieldnames=names)
    writer.writeheader()
    writer.writerows(result.rows)
    write_text_atomic(folder / "per_image.csv", buf.getvalue())
    out = {**meta, **result.summary(ks)}
    write_json_atomic(folder / "summary.json", out)
    return out


def format_summary(s: dict, k: int) -> str:
    """One human line per split, e.g. 'image-wise (val scenes): top-1 80.0 %, top-5 90.0 % of 10 images'."""
    lines = []
    for name, label in (("image_wise", "image-wise"), ("object_wise", "object-wise (held-out objects)")):
        part = s.get(name, {})
        if not part.get("images"):
            lines.append(f"{label}: no images with ground truth")
            continue
        lines.append(f"{label}: IoU accuracy top-1 {100 * part['top1']:.1f} %, top-{k} {100 * part[f'top{k}']:.1f} % of {part['images']}")
    return "\n".join(lines)
