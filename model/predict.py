"""Grasps from depth images with a trained network: JSON in pixels and in the camera frame, overlays.

:func:`predict_image` is the path for a real image: it takes depth in metres (0 = no reading),
the camera intrinsics and optionally a workspace (pixel box or mask); it brings the image to the
pixel density the network was trained at (model.json ``pixel_density``: pixels per metre at the
working distance, the median valid depth), runs the network there, keeps peaks off invalid
(hole-filled) pixels and outside the workspace, and maps the grasps back to the image's pixels.
Without intrinsics it runs on the image as it comes and says so (``notes``). With ``hand`` (and
intrinsics) only the grasps the hand can execute in the image are kept (model/hand_check.py). A
network with a room head ranks by quality times room only inside a workspace and without the hand
check (model/postprocess.py :func:`~bingrasp.model.postprocess.room_ranking`); otherwise it ranks by
quality and says so.

The camera-frame grasp assumes a top-down approach along the optical axis (GG-CNN's
assumption): +z of the grasp frame is the camera's +z, +y (closing axis) lies in the
image plane along the predicted angle, the origin is the back-projected centre pixel
at the surface depth (median of the valid depth in a 5x5 window) plus ``depth_offset_m``.
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

import numpy as np

from ..common.atomic import write_json_atomic
from ..common.camera import Intrinsics, pixel_length_to_m, top_down_grasp_pose
from ..common.rects import to_annotation
from ..scene.hand_room import pixel_depth
from .depth_io import DepthError, Normaliser, check_plausible, fill_holes, read_depth, stored_as_counts, working_distance
from .hand_check import CANDIDATES_PER_GRASP, NEEDS_INTRINSICS, executable
from .postprocess import DecodedMaps, PostprocessConfig, decode_heads, grasps_from_maps, room_ranking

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
    """Raw heads (4 or 5, H, W) averaged over mirrored copies of the input ``x`` (H, W) (test-time augmentation).

    Each copy's heads are mirrored back; a single mirror turns a closing angle a into -a, so its
    sin 2a head changes sign (a half turn keeps the angle). The average of (cos 2a, sin 2a) is
    decoded as usual (model/postprocess.py), so disagreeing angles lower neither quality nor width.
    """
    total = None
    for axes in flips:
        heads = np.asarray(predictor(np.flip(x, axes).copy() if axes else x)[0], dtype=np.float32)
        heads = np.flip(heads, tuple(a + 1 for a in axes)) if axes else heads
        if len(axes) == 1:
            heads = heads.copy()
            heads[2] = -heads[2]
        total = heads if total is None else total + heads
    return total / len(flips)


def predict_depth(
    predictor, depth: np.ndarray, meta: dict, post: PostprocessConfig, K: Intrinsics | None = None, depth_offset_m: float = 0.0, flips=((),)
):
    """(grasp dicts best first, decoded maps) for one depth image in metres; ``flips``: mirrored copies to average (:data:`FLIPS`)."""
    norm = Normaliser(meta["normalisation"]["mode"], meta["normalisation"].get("offset_m", 0.0))
    heads = flip_averaged_heads(predictor, norm(depth), flips)
    maps = decode_heads(heads, meta["width_scale_px"], post)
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


ROOM_WITHOUT_WORKSPACE = (
    "room head: grasps ranked by quality alone, as no workspace was given (the room is learned for grasps inside a carrier); "
    "give the carrier's inside (--workspace) to rank by quality times room"
)
ROOM_HAND_CHECKED = "room head: grasps ranked by quality alone, as the hand check decides the hand's room in the image"
SCALE_LIMITS = (0.25, 4.0)  # pixel-density rescaling beyond this is refused as implausible intrinsics or depth


def parse_workspace(text: str | None, shape: tuple[int, int]) -> np.ndarray | None:
    """Workspace mask (H, W) bool from a pixel box 'x0,y0,x1,y1' (x1, y1 exclusive) or a mask image / .npy (non-zero inside)."""
    if not text:
        return None
    h, w = shape
    path = Path(text)
    if path.suffix.lower() in (".png", ".npy", ".tif", ".tiff"):
        if not path.is_file():
            raise ValueError(f"workspace mask {path}: no such file")
        if path.suffix.lower() == ".npy":
            try:
                m = np.load(path, allow_pickle=False)
            except (ValueError, EOFError, OSError) as err:
                raise ValueError(f"workspace mask {path}: not a plain numpy array ({type(err).__name__}); save a 2D array") from None
        else:
            import cv2

            m = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
            if m is None:
                raise ValueError(f"workspace mask {path}: not a readable image")
        m = np.asarray(m)
        if m.ndim == 3:
            m = m[..., 0]
        if m.shape != (h, w):
            raise ValueError(
                f"workspace mask {path}: {m.shape[1]}x{m.shape[0]} px, the depth image is {w}x{h}; give a mask of the same size"
            )
        mask = m != 0
    else:
        try:
            x0, y0, x1, y1 = (int(round(float(v))) for v in text.split(","))
        except ValueError:
            raise ValueError(f"workspace {text!r}: give a pixel box 'x0,y0,x1,y1' or a mask file (.png/.npy)") from None
        x0, x1, y0, y1 = max(x0, 0), min(x1, w), max(y0, 0), min(y1, h)
        if x1 <= x0 or y1 <= y0:
            raise ValueError(f"workspace {text!r}: the box holds no pixel of the {w}x{h} image")
        mask = np.zeros((h, w), bool)
        mask[y0:y1, x0:x1] = True
    if not mask.any():
        raise ValueError(f"workspace {text}: empty mask")
    return mask


def density_scale(
    meta: dict, depth: np.ndarray, K: Intrinsics | None, workspace: np.ndarray | None = None
) -> tuple[float, float, list[str]]:
    """(sx, sy, notes): the resize that gives the image the training images' pixels per metre at the working distance."""
    pd = meta.get("pixel_density") or {}
    if K is None:
        return (
            1.0,
            1.0,
            [
                "no intrinsics: the image is used at its own pixel density (objects may look larger or smaller than in "
                "training, which lowers accuracy) and grasps have pixel coordinates only, no camera-frame pose; "
                "pass --intrinsics fx,fy,cx,cy or a JSON file with K"
            ],
        )
    if not pd.get("px_per_m"):
        return (
            1.0,
            1.0,
            [
                "model.json has no pixel_density (trained by an older bingrasp): the image is used at its own pixel "
                "density; retrain to store it"
            ],
        )
    z = working_distance(depth, workspace)
    sx, sy = pd["px_per_m"] * z / K.fx, pd["px_per_m"] * z / K.fy
    lo, hi = SCALE_LIMITS
    if not (lo <= sx <= hi and lo <= sy <= hi):
        raise ValueError(
            f"matching the training pixel density ({pd['px_per_m']:.0f} px/m) needs a resize by {sx:.3g} x {sy:.3g} "
            f"(focal {K.fx:.1f} px, working distance {z:.3f} m): outside {lo}-{hi}; check the intrinsics (pixels, not mm) "
            "and the depth unit (metres)"
        )
    return (
        sx,
        sy,
        [
            f"resized by {sx:.3f} x {sy:.3f} to the training pixel density ({pd['px_per_m']:.0f} px/m; this image "
            f"{K.fx / z:.0f} px/m at its working distance {z:.3f} m)"
        ],
    )


def _resize(a: np.ndarray, size_wh: tuple[int, int], shrink: bool) -> np.ndarray:
    import cv2

    return cv2.resize(np.asarray(a, np.float32), size_wh, interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)


def predict_image(
    predictor,
    depth: np.ndarray,
    meta: dict,
    post: PostprocessConfig,
    K: Intrinsics | None = None,
    workspace: np.ndarray | None = None,
    depth_offset_m: float = 0.0,
    flips=((),),
    match_density: bool = True,
    hand=None,
) -> dict:
    """Grasps on one real depth image (metres, 0 = no reading), best first; with ``hand`` (scene/hand_room.py
    HandShape) only those it can execute, each with its ``hand`` placement (model/hand_check.py).

    Returns a dict: ``grasps`` (each with rank, quality in [0, 1], the rectangle in the image's pixels and, with ``K``, the
    camera-frame pose), ``rects`` (n, 5) image pixels, ``quality`` (H, W) the quality map at the image's size (0 where no grasp
    may be), ``allowed`` (H, W) where grasps may be, ``scale`` (sx, sy) and ``notes`` (what was done, what is limited).
    """
    depth = np.asarray(depth, np.float32)
    h, w = depth.shape
    if K is not None and K.has_size and (K.width, K.height) != (w, h):
        raise ValueError(
            f"the intrinsics are for {K.width}x{K.height} px, the depth image is {w}x{h}; give the depth camera's own "
            "intrinsics (or scale them with the image)"
        )
    if hand is not None and K is None:
        raise ValueError(f"{NEEDS_INTRINSICS}; give them (predict --intrinsics)")
    if workspace is not None and workspace.shape != (h, w):
        raise ValueError(f"workspace mask {workspace.shape[1]}x{workspace.shape[0]} px, the depth image {w}x{h}")
    valid = depth > 0
    sx, sy, notes = density_scale(meta, depth, K, workspace) if match_density else (1.0, 1.0, ["pixel density matching turned off"])
    ranked = room_ranking(post, workspace, hand_checked=hand is not None)
    if meta.get("room_head") and post.use_room and not ranked.use_room:
        notes.append(ROOM_HAND_CHECKED if hand is not None else ROOM_WITHOUT_WORKSPACE)
    post = ranked
    ws, hs = max(int(round(w * sx)), 12), max(int(round(h * sy)), 12)
    filled = fill_holes(depth)
    if (ws, hs) != (w, h):
        shrink = ws * hs < w * h
        filled_s = _resize(filled, (ws, hs), shrink)
        valid_s = _resize(valid, (ws, hs), shrink) >= 1 - 1e-6  # a pixel touching a hole counts as a hole
        allowed_ws = _resize(workspace, (ws, hs), False) >= 0.5 if workspace is not None else None
    else:
        filled_s, valid_s, allowed_ws = filled, valid, workspace
    allowed = valid_s if allowed_ws is None else valid_s & allowed_ws
    norm = Normaliser(meta["normalisation"]["mode"], meta["normalisation"].get("offset_m", 0.0))
    x = norm.apply(filled_s, norm.params(np.where(valid_s, filled_s, 0)))
    heads = flip_averaged_heads(predictor, x, flips)
    maps = decode_heads(heads, meta["width_scale_px"], post)
    maps = DecodedMaps(quality=np.clip(maps.quality, 0.0, 1.0), angle=maps.angle, width=maps.width, room=maps.room)
    candidates = post if hand is None else dataclasses.replace(post, top_k=post.top_k * CANDIDATES_PER_GRASP)
    rects, qual = grasps_from_maps(maps, candidates, allowed)
    rects = np.asarray(rects, float).reshape(-1, 5).copy()
    room = None if maps.room is None else maps.room[rects[:, 1].astype(int), rects[:, 0].astype(int)].astype(float)
    rects[:, 0] *= w / ws
    rects[:, 1] *= h / hs
    rects[:, 3:5] /= np.sqrt((ws / w) * (hs / h))
    allowed_full = valid if workspace is None else valid & workspace
    keep = np.array([bool(allowed_full[min(int(r[1]), h - 1), min(int(r[0]), w - 1)]) for r in rects], bool)
    rects, qual = rects[keep], np.asarray(qual, float)[keep]  # never a grasp on a pixel without a reading or outside the workspace
    room = None if room is None else room[keep]
    placements = None
    if hand is not None:
        checked = len(qual)
        order, rects, placements = executable(rects, depth, K.K, hand, limit=post.top_k)
        qual, room = qual[order], None if room is None else room[order]
        notes.append(f"hand check: {len(order)} grasp(s) with room for the hand, searched among the network's {checked} best peaks")
    grasps = []
    for rank, (r, q) in enumerate(zip(rects, qual), start=1):
        g = {"rank": rank, "quality": float(np.clip(q, 0.0, 1.0)), **to_annotation(r)}
        if placements is not None:
            g["hand"] = placements[rank - 1]
        if room is not None:  # a network with a room head ranks by quality times this
            g["room"] = float(room[rank - 1])
        if K is not None:
            cam = grasp_in_camera(r, depth, K, depth_offset_m)
            if cam is not None:
                g.update(cam)
        grasps.append(g)
    quality = np.clip(_resize(maps.quality, (w, h), False), 0.0, 1.0) if (ws, hs) != (w, h) else maps.quality
    quality = np.where(allowed_full, quality, 0.0).astype(np.float32)
    return {
        "grasps": grasps,
        "rects": rects,
        "quality": quality,
        "allowed": allowed_full,
        "scale": (float(ws / w), float(hs / h)),
        "network_input_px": (ws, hs),
        "notes": notes,
    }


def load_predictor(model_path, backend: str | None = None, device: str = "auto", top_k: int = 5):
    """(predictor, meta, post) of a trained model; ``backend`` None: the fastest one for the hardware (engine.default_backend)."""
    from .checkpoint import load_model
    from .engine import Predictor, default_backend, resolve_device

    model, meta = load_model(model_path)
    saved = {k: v for k, v in meta.get("postprocess", {}).items() if k in {f.name for f in dataclasses.fields(PostprocessConfig)}}
    post = PostprocessConfig(**{**saved, "top_k": top_k})
    backend = backend or default_backend(resolve_device(device) if device != "auto" else resolve_device("auto"))
    return Predictor(model, backend=backend, device=device, input_scale=meta.get("input_scale", 1.0)), meta, post


def predict_files(
    model_path,
    paths,
    out: str | Path,
    *,
    backend: str | None = None,
    device: str = "auto",
    top_k: int = 5,
    png_scale_m: float = 0.001,
    intrinsics: Intrinsics | None = None,
    depth_offset_m: float = 0.0,
    workspace: str | None = None,
    overlay: bool = True,
    progress: bool = True,
    flips=((),),
    hand=None,
) -> list[dict]:
    """Predict on each depth file; writes ``<stem>.grasps.json`` (and ``<stem>.overlay.png``) into ``out``.

    A file that cannot be used gives ``{"image", "error"}`` (the message names the file and the fix) and the rest go on.
    """
    from .overlay import grasp_overlay, write_overlay

    predictor, meta, post = load_predictor(model_path, backend, device, top_k)
    out = Path(out)
    results = []
    items = list(paths)
    if progress:
        from tqdm import tqdm

        items = tqdm(items, desc="predict", unit="image")
    for path in items:
        path = Path(path)
        try:
            depth = check_plausible(read_depth(path, png_scale_m), path)
            mask = parse_workspace(workspace, depth.shape)
            res = predict_image(predictor, depth, meta, post, intrinsics, mask, depth_offset_m, flips, hand=hand)
            if stored_as_counts(path):
                unit = "millimetres" if png_scale_m == 0.001 else f"counts of {png_scale_m:g} m"
                res["notes"].insert(0, f"integer depth read as {unit} (--png-scale {png_scale_m:g}); float files are metres")
        except (DepthError, ValueError) as err:
            msg = str(err) if str(path) in str(err) else f"{path}: {err}"
            log.error("%s", msg)
            results.append({"image": str(path), "error": msg})
            continue
        doc = {
            "format": "bingrasp.ggcnn_predictions",
            "version": "1.1",
            "image": str(path),
            "model": str(model_path),
            "network": meta["network"],
            "backend": predictor.backend,
            "normalisation": meta["normalisation"],
            "intrinsics": dataclasses.asdict(intrinsics) if intrinsics else None,
            "workspace": workspace,
            "hand_check": hand is not None,
            "scale": list(res["scale"]),
            "notes": res["notes"],
            "grasps": res["grasps"],
        }
        write_json_atomic(out / f"{path.stem}.grasps.json", doc)
        if overlay:
            write_overlay(out / f"{path.stem}.overlay.png", grasp_overlay(depth, res["rects"], None, None, res["quality"]))
        results.append(doc)
    return results
