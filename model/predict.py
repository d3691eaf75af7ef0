"""Grasps from depth images with a trained network: JSON in pixels and in the camera frame, overlays.

The camera-frame grasp assumes a top-down approach along the optical axis (GG-CNN's
assumption): +z of the grasp frame is the camera's +z, +y (closing axis) lies in the
image plane along the predicted angle, the origin is the back-projected centre pixel
at the surface depth (median of the valid depth in a 5x5 window) plus ``depth_offset_m``.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ..common.atomic import write_json_atomic
from ..common.camera import Intrinsics, pixel_length_to_m, top_down_grasp_pose
from .depth_io import DepthError, Normaliser, read_depth
from .hand_room import pixel_depth
from .postprocess import PostprocessConfig, decode, grasps_from_maps
from .rect import to_annotation

log = logging.getLogger(__name__)


def grasp_in_camera(rect, depth: np.ndarray, K: Intrinsics, depth_offset_m: float = 0.0) -> dict | None:
    """T_cam_grasp (4x4), width_m and surface depth of a pixel grasp; None where depth is missing."""
    cu, cv, angle, width_px, jaw_px = (float(v) for v in rect)
    try:
        z_surface = pixel_depth(depth, cu, cv)
    except ValueError:
        return None
    T = top_down_grasp_pose(cu, cv, angle, z_surface + depth_offset_m, K.K)
    p = T[:3, 3]
    width_m = pixel_length_to_m(width_px, angle, z_surface, K.K)  # along the closing axis
    jaw_m = pixel_length_to_m(jaw_px, angle + np.pi / 2, z_surface, K.K)  # the finger size, across it
    return {"T_cam_grasp": T.tolist(), "position_m": p.tolist(), "width_m": width_m, "jaw_m": jaw_m, "surface_depth_m": z_surface}


FLIPS = ((), (1,), (0,), (0, 1))  # image axes mirrored: none, left-right, up-down, both (a half turn)


def flip_averaged_heads(predictor, x: np.ndarray, flips=FLIPS) -> np.ndarray:
    """Raw heads (4, H, W) averaged over mirrored copies of the input ``x`` (H, W) (test-time augmentation).

    Each copy's heads are mirrored back; a single mirror turns a closing angle a into -a, so its
    sin 2a head changes sign (a half turn keeps the angle). The average of (cos 2a, sin 2a) is
    decoded as usual (model/postprocess.py), so disagreeing angles lower neither quality nor width.
    """
    total = None
    for axes in flips:
        heads = np.asarray(predictor(np.flip(x, axes).copy() if axes else x)[0], dtype=np.float32)
        heads = np.flip(heads, tuple(a + 1 for a in axes)) if axes else heads
        if len(axes) == 1:
            heads = heads * np.array([1, 1, -1, 1], np.float32)[:, None, None]
        total = heads if total is None else total + heads
    return total / len(flips)


def predict_depth(predictor, depth: np.ndarray, meta: dict, post: PostprocessConfig, K: Intrinsics | None = None, depth_offset_m: float = 0.0,
                  flips=((),)):
    """(grasp dicts best first, decoded maps) for one depth image in metres; ``flips``: mirrored copies to average (:data:`FLIPS`)."""
    norm = Normaliser(meta["normalisation"]["mode"], meta["normalisation"].get("offset_m", 0.0))
    heads = flip_averaged_heads(predictor, norm(depth), flips)
    maps = decode(heads[0], heads[1], heads[2], heads[3], meta["width_scale_px"], post)
    rects, qual = grasps_from_maps(maps, post)
    grasps = []
    for rank, (r, q) in enumerate(zip(rects, qual), start=1):
        g = {"rank": rank, "quality": float(q), **to_annotation(r)}
        if K is not None:
            cam = grasp_in_camera(r, depth, K, depth_offset_m)
            if cam is not None:
                g.update(cam)
        grasps.append(g)
    return grasps, maps, rects


def predict_files(model_path, paths, out: str | Path, *, backend: str = "channels_last", device: str = "auto", top_k: int = 5,
                  png_scale_m: float = 0.001, intrinsics: Intrinsics | None = None, depth_offset_m: float = 0.0,
                  overlay: bool = True, progress: bool = True) -> list[dict]:
    """Predict on each depth file; writes ``<stem>.grasps.json`` (and ``<stem>.overlay.png``) into ``out``."""
    import dataclasses

    from .checkpoint import load_model
    from .engine import Predictor
    from .overlay import grasp_overlay, write_png

    model, meta = load_model(model_path)
    saved = {k: v for k, v in meta.get("postprocess", {}).items() if k in {f.name for f in dataclasses.fields(PostprocessConfig)}}
    post = PostprocessConfig(**{**saved, "top_k": top_k})
    predictor = Predictor(model, backend=backend, device=device, input_scale=meta.get("input_scale", 1.0))
    out = Path(out)
    results = []
    items = list(paths)
    if progress:
        from tqdm import tqdm

        items = tqdm(items, desc="predict", unit="image")
    for path in items:
        path = Path(path)
        try:
            depth = read_depth(path, png_scale_m)
        except DepthError as err:
            log.error("%s", err)
            results.append({"image": str(path), "error": str(err)})
            continue
        grasps, maps, rects = predict_depth(predictor, depth, meta, post, intrinsics, depth_offset_m)
        doc = {"format": "bingrasp.ggcnn_predictions", "version": "1.0", "image": str(path), "model": str(model_path),
               "network": meta["network"], "backend": backend, "normalisation": meta["normalisation"],
               "intrinsics": dataclasses.asdict(intrinsics) if intrinsics else None, "grasps": grasps}
        write_json_atomic(out / f"{path.stem}.grasps.json", doc)
        if overlay:
            write_png(out / f"{path.stem}.overlay.png", grasp_overlay(depth, rects, None, None, maps.quality))
        results.append(doc)
    return results
