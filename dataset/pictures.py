"""Pictures of a dataset: grasp overlays on RGB and depth, false-colour masks, a contact sheet.

Per scene (``OUT/<scene_id>/``): ``rgb_grasps.png`` and ``depth_grasps.png`` with the
grasp rectangles coloured by quality (red 0 -> yellow -> green 1); reachable grasps solid
with thick finger edges, rejected ones faint with a one-letter reason code (legend
below); ``instances.png`` and ``classes.png`` in false colour; ``panel.png`` with all
four. ``OUT/contact_sheet.png`` tiles the RGB overlays of many scenes.
"""

from __future__ import annotations

import colorsys
from pathlib import Path

import cv2
import numpy as np

from ..common import rejection
from ..common.dataset_layout import DatasetError
from ..common.png import write_png
from ..common.rects import Rect
from .config import PicturesConfig
from .reader import Dataset, Scene

REASON_CODES = {name: r.code for name, r in rejection.BY_NAME.items()}
FONT = cv2.FONT_HERSHEY_SIMPLEX
SHIFT = 4


def quality_color(q: float) -> tuple:
    """BGR colour of a quality in [0, 1]: red, yellow at 0.5, green."""
    q = float(np.clip(q, 0.0, 1.0))
    r, g = (1.0, 2 * q) if q < 0.5 else (2 * (1 - q), 1.0)
    return (40, int(round(215 * g)), int(round(235 * r)))


def id_color(k: int) -> tuple:
    """A distinct BGR colour per id (golden-ratio hues), black for 0."""
    if k == 0:
        return (0, 0, 0)
    r, g, b = colorsys.hsv_to_rgb((k * 0.618033988749895) % 1.0, 0.75, 0.95)
    return (int(b * 255), int(g * 255), int(r * 255))


def false_color(mask: np.ndarray) -> np.ndarray:
    ids = np.unique(mask)
    lut = np.zeros((int(ids.max()) + 1, 3), np.uint8)
    for k in ids:
        lut[k] = id_color(int(k))
    return lut[mask]


def depth_color(depth: np.ndarray) -> np.ndarray:
    """Turbo colour map between the 2nd and 98th percentile of the valid depth; black where invalid."""
    valid = depth > 0
    out = np.zeros(depth.shape + (3,), np.uint8)
    if valid.any():
        lo, hi = np.percentile(depth[valid], [2, 98])
        norm = np.clip((depth - lo) / max(hi - lo, 1e-6), 0, 1)
        out = cv2.applyColorMap((255 - norm * 255).astype(np.uint8), cv2.COLORMAP_TURBO)
        out[~valid] = 0
    return out


def _pt(p, scale):
    return tuple(int(round(c)) for c in (np.asarray(p) * scale - 0.5) * (1 << SHIFT))


def draw_grasps(image: np.ndarray, grasps: list[dict], scale: float, cfg: PicturesConfig) -> np.ndarray:
    """Rectangles on a BGR image already resized by ``scale``."""
    reach = sorted((g for g in grasps if g.get("reachable")), key=lambda g: g["quality"])
    rejected = [g for g in grasps if not g.get("reachable")] if cfg.show_rejected else []
    budget = cfg.max_grasps
    reach = reach[-budget:]
    rejected = sorted(rejected, key=lambda g: -g["quality"])[: max(budget - len(reach), 0)]
    out = image.copy()
    if rejected:
        faint = out.copy()
        for g in rejected:
            c = Rect.from_annotation(g["rect"]).corners()
            pts = np.array([_pt(p, scale) for p in c], np.int32)
            cv2.polylines(faint, [pts], True, quality_color(g["quality"]), 1, cv2.LINE_AA, SHIFT)
            code = REASON_CODES.get(g.get("reason"), "?")
            u, v = Rect.from_annotation(g["rect"]).u * scale, Rect.from_annotation(g["rect"]).v * scale
            cv2.putText(faint, code, (int(u) - 4, int(v) + 4), FONT, 0.35, (235, 235, 235), 1, cv2.LINE_AA)
        out = cv2.addWeighted(faint, 0.45, out, 0.55, 0)
    for g in reach:
        c = Rect.from_annotation(g["rect"]).corners()
        col = quality_color(g["quality"])
        p = [_pt(x, scale) for x in c]
        cv2.line(out, p[0], p[1], col, 1, cv2.LINE_AA, SHIFT)
        cv2.line(out, p[2], p[3], col, 1, cv2.LINE_AA, SHIFT)
        cv2.line(out, p[1], p[2], col, 3, cv2.LINE_AA, SHIFT)  # the fingers
        cv2.line(out, p[3], p[0], col, 3, cv2.LINE_AA, SHIFT)
    return out


def _label(image, text):
    bar = np.full((22, image.shape[1], 3), 30, np.uint8)
    cv2.putText(bar, text, (6, 16), FONT, 0.5, (240, 240, 240), 1, cv2.LINE_AA)
    return np.vstack([bar, image])


def legend(width: int) -> np.ndarray:
    """Quality colour bar and the reason codes."""
    img = np.full((48, width, 3), 30, np.uint8)
    bar_w = min(200, width // 3)
    for x in range(bar_w):
        img[6:18, 10 + x] = quality_color(x / max(bar_w - 1, 1))
    cv2.putText(img, "quality 0", (10, 34), FONT, 0.4, (230, 230, 230), 1, cv2.LINE_AA)
    cv2.putText(img, "1", (bar_w + 2, 34), FONT, 0.4, (230, 230, 230), 1, cv2.LINE_AA)
    text = "solid: reachable (thick = fingers)   faint: rejected  " + "  ".join(
        f"{c}={r.replace('_', ' ')}" for r, c in REASON_CODES.items()
    )
    x0 = bar_w + 30
    words, line, y = text.split("  "), "", 16
    for w in words:
        trial = (line + "  " + w).strip()
        if cv2.getTextSize(trial, FONT, 0.38, 1)[0][0] > width - x0 - 6 and line:
            cv2.putText(img, line, (x0, y), FONT, 0.38, (230, 230, 230), 1, cv2.LINE_AA)
            line, y = w, y + 15
        else:
            line = trial
    cv2.putText(img, line, (x0, y), FONT, 0.38, (230, 230, 230), 1, cv2.LINE_AA)
    return img


def scene_pictures(scene: Scene, cfg: PicturesConfig) -> dict:
    """BGR images of one scene: rgb_grasps, depth_grasps, instances, classes, panel."""
    scale = max(1, int(round(640 / scene.width)))
    size = (scene.width * scale, scene.height * scale)
    grasps = scene.annotation.get("grasps", [])
    depth = scene.depth()
    if scene.has("rgb"):
        rgb = cv2.resize(cv2.cvtColor(scene.rgb(), cv2.COLOR_RGB2BGR), size, interpolation=cv2.INTER_LINEAR)
    else:
        rgb = cv2.cvtColor(cv2.resize(depth_color(depth), size, interpolation=cv2.INTER_NEAREST), cv2.COLOR_BGR2GRAY)
        rgb = cv2.cvtColor(rgb, cv2.COLOR_GRAY2BGR)
    pics = {
        "rgb_grasps": draw_grasps(rgb, grasps, scale, cfg),
        "depth_grasps": draw_grasps(cv2.resize(depth_color(depth), size, interpolation=cv2.INTER_NEAREST), grasps, scale, cfg),
        "instances": cv2.resize(false_color(scene.instance_mask()), size, interpolation=cv2.INTER_NEAREST),
        "classes": cv2.resize(false_color(scene.class_mask()), size, interpolation=cv2.INTER_NEAREST),
    }
    n_reach = sum(1 for g in grasps if g.get("reachable"))
    top = np.hstack(
        [
            _label(pics["rgb_grasps"], f"{scene.scene_id}: RGB, {n_reach}/{len(grasps)} grasps reachable"),
            _label(pics["depth_grasps"], "depth (turbo, near = red)"),
        ]
    )
    bottom = np.hstack([_label(pics["instances"], f"instances ({len(scene.instances())})"), _label(pics["classes"], "classes")])
    panel = np.vstack([top, bottom])
    pics["panel"] = np.vstack([panel, legend(panel.shape[1])])
    return pics


def contact_sheet(thumbs: list[tuple[str, np.ndarray]], cfg: PicturesConfig) -> np.ndarray:
    """Tile (label, BGR image) pairs, ``sheet_columns`` a row, each ``thumb_width`` wide."""
    tiles = []
    for text, img in thumbs:
        h = int(round(img.shape[0] * cfg.thumb_width / img.shape[1]))
        tiles.append(_label(cv2.resize(img, (cfg.thumb_width, h), interpolation=cv2.INTER_AREA), text))
    th = max(t.shape[0] for t in tiles)
    tiles = [np.vstack([t, np.full((th - t.shape[0], t.shape[1], 3), 30, np.uint8)]) for t in tiles]
    cols = min(cfg.sheet_columns, len(tiles))
    blank = np.full_like(tiles[0], 30)
    rows = [np.hstack(tiles[k : k + cols] + [blank] * (cols - len(tiles[k : k + cols]))) for k in range(0, len(tiles), cols)]
    sheet = np.vstack(rows)
    return np.vstack([sheet, legend(sheet.shape[1])])


def write_pictures(dataset: Dataset, out: Path, cfg: PicturesConfig, progress=None) -> dict:
    """Write per-scene pictures and the contact sheet; a scene that fails is listed and skipped."""
    out = Path(out)
    scenes = list(dataset.scenes(limit=cfg.max_scenes or None))
    thumbs, errors = [], []
    for scene in progress(scenes) if progress else scenes:
        try:
            pics = scene_pictures(scene, cfg)
        except DatasetError as err:
            errors.append((scene.scene_id, str(err)))
            continue
        for name, img in pics.items():
            write_png(out / scene.scene_id / f"{name}.png", img, channel_order="bgr")
        if len(thumbs) < cfg.sheet_scenes:
            grasps = scene.annotation.get("grasps", [])
            thumbs.append((f"{scene.scene_id}  {sum(1 for g in grasps if g.get('reachable'))}/{len(grasps)}", pics["rgb_grasps"]))
    sheet_path = out / "contact_sheet.png"
    if thumbs:
        write_png(sheet_path, contact_sheet(thumbs, cfg), channel_order="bgr")
    return {"folder": str(out), "scenes": len(scenes) - len(errors), "contact_sheet": str(sheet_path) if thumbs else None, "errors": errors}
