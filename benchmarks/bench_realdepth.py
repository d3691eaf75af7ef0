"""Grasps on real depth images with object masks: how many land on the object, the border, an edge.

    .venv/bin/python benchmarks/bench_realdepth.py --images ../shared/realdepth/primesense_single_object --model runs/ggcnn

The folder holds ``depth_N.npy`` (or ``depth_N.png``, 16-bit mm), ``segmask_N.png`` (non-zero on the
object) and ``intrinsics.json`` (K, or fx, fy, cx, cy, width, height). For each image the model's
``predict`` path runs (model/predict.py ``predict_image``: pixel density matched through the
intrinsics, no grasp on invalid pixels) and each of the top-k grasps is classed by its centre pixel:
``object`` (inside the mask), ``border`` (within ``--border-px`` of the image edge), ``edge`` (off the
object on a depth discontinuity: the depth within ``--edge-window`` px spans more than
``--edge-step-m``, e.g. the table edge), or ``background``. Prints top-1 (of N images) and top-k
(of k N grasps) per class (``--hand-check``: of the grasps the Panda hand can execute), writes a contact sheet of overlays (``--sheet``) and, with
``--record``, the figures into benchmarks/RESULTS.md. A dev set: look, don't tune.
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # a checkout without the editable install
sys.path.insert(0, str(Path(__file__).resolve().parent))

CLASSES = ("object", "border", "edge", "background")


def find_images(folder: Path) -> list[tuple[Path, Path]]:
    """(depth file, mask file) pairs of a real-depth folder, in index order."""
    pairs = []
    for depth in sorted(folder.glob("depth_*.*"), key=lambda p: int(re.sub(r"\D", "", p.stem) or 0)):
        if depth.suffix.lower() not in (".npy", ".png"):
            continue
        mask = folder / f"segmask_{depth.stem.split('_', 1)[1]}.png"
        if mask.is_file():
            pairs.append((depth, mask))
    return pairs


def classify(u: float, v: float, depth: np.ndarray, mask: np.ndarray, border_px: int, window: int, step_m: float) -> str:
    h, w = depth.shape
    iu, iv = min(int(u), w - 1), min(int(v), h - 1)
    if mask[iv, iu]:
        return "object"
    if min(u, v, w - u, h - v) < border_px:
        return "border"
    r = window // 2
    patch = depth[max(iv - r, 0) : iv + r + 1, max(iu - r, 0) : iu + r + 1]
    valid = patch[patch > 0]
    if valid.size and float(valid.max() - valid.min()) > step_m:
        return "edge"
    return "background"


def overlay_tile(depth, mask, rects, classes, label):
    import cv2

    from bingrasp.model.overlay import depth_colour, draw_rects

    img = depth_colour(depth)
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    cv2.drawContours(img, contours, -1, (255, 160, 0), 1)
    colours = {"object": (0, 200, 0), "border": (0, 0, 255), "edge": (0, 140, 255), "background": (200, 0, 200)}
    for rank in range(len(rects) - 1, -1, -1):
        draw_rects(img, rects[rank : rank + 1], colours[classes[rank]], 2 if rank == 0 else 1, labels=[rank + 1])
    cv2.putText(img, label, (6, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 2, cv2.LINE_AA)
    return img


def contact_sheet(tiles, cols: int = 5, tile_w: int = 320):
    import cv2

    small = [cv2.resize(t, (tile_w, int(round(t.shape[0] * tile_w / t.shape[1]))), interpolation=cv2.INTER_AREA) for t in tiles]
    th = max(t.shape[0] for t in small)
    rows = -(-len(small) // cols)
    sheet = np.zeros((rows * th, cols * tile_w, 3), np.uint8)
    for i, t in enumerate(small):
        r, c = divmod(i, cols)
        sheet[r * th : r * th + t.shape[0], c * tile_w : (c + 1) * tile_w] = t
    return sheet


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--images", type=Path, required=True, help="folder with depth_N, segmask_N.png and intrinsics.json")
    ap.add_argument("--model", type=Path, required=True, help="trained model folder")
    ap.add_argument("--top-k", type=int, default=5)
    ap.add_argument("--border-px", type=int, default=10)
    ap.add_argument("--edge-window", type=int, default=7, help="px: window of the discontinuity test")
    ap.add_argument("--edge-step-m", type=float, default=0.02, help="m: depth span that makes a discontinuity")
    ap.add_argument(
        "--threshold",
        type=float,
        default=0.0,
        help="lowest quality of a proposed grasp (0: always the best k peaks, as the picking planner; the model's own threshold with -1)",
    )
    ap.add_argument("--no-intrinsics", action="store_true", help="run without intrinsics (no pixel-density match)")
    ap.add_argument("--flips", action="store_true", help="average over the image and its mirror images")
    ap.add_argument("--hand-check", action="store_true", help="keep only grasps the Panda hand can execute (predict --hand-check)")
    ap.add_argument("--backend", default=None, help="inference backend (default: the hardware's, engine.default_backend)")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--sheet", type=Path, help="contact sheet of the overlays to write (e.g. docs/realdepth_overlays.png)")
    ap.add_argument("--label", default="", help="name of this run in the output and RESULTS.md")
    ap.add_argument("--record", action="store_true", help="write the figures into benchmarks/RESULTS.md")
    ap.add_argument("--json", type=Path, help="write the counts as JSON (the demo's summary reads it)")
    args = ap.parse_args(argv)

    import cv2

    from bingrasp.common.camera import Intrinsics
    from bingrasp.model.depth_io import check_plausible, read_depth
    from bingrasp.model.engine import cpu_description, keep_freed_memory, set_threads
    from bingrasp.model.hand_check import NEEDS_INTRINSICS
    from bingrasp.model.predict import FLIPS, load_predictor, predict_image

    set_threads(args.threads)
    keep_freed_memory()  # as predict does
    pairs = find_images(args.images)
    if not pairs:
        print(f"error: {args.images}: no depth_N.npy/png with a segmask_N.png beside it", file=sys.stderr)
        return 2
    K = None if args.no_intrinsics else Intrinsics.parse(str(args.images / "intrinsics.json"))
    if args.hand_check and K is None:
        print(f"error: --hand-check: {NEEDS_INTRINSICS}; drop --no-intrinsics", file=sys.stderr)
        return 2
    hand = None
    if args.hand_check:
        from bingrasp.scene.hand_room import HandShape

        hand = HandShape()  # the Panda hand's parts
    predictor, meta, post = load_predictor(args.model, args.backend, "cpu", args.top_k)
    if args.threshold >= 0:
        import dataclasses

        post = dataclasses.replace(post, threshold=args.threshold)
    lines = [
        f"{cpu_description()}; backend {predictor.backend}",
        f"model {args.model} ({meta['network']}, train.sensor {meta.get('train', {}).get('sensor', 'n/a (older run)')}, "
        f"pixel density {meta.get('pixel_density', {}) and round(meta['pixel_density']['px_per_m'])} px/m), images {args.images} ({len(pairs)}), "
        f"intrinsics {'none' if K is None else 'yes'}, flips {'on' if args.flips else 'off'}, hand check "
        f"{'on' if hand else 'off'}{', ' + args.label if args.label else ''}",
    ]
    top1 = dict.fromkeys(CLASSES, 0)
    topk = dict.fromkeys(CLASSES, 0)
    missing_k = 0
    tiles, times = [], []
    for depth_path, mask_path in pairs:
        depth = check_plausible(read_depth(depth_path), depth_path)
        mask = cv2.imread(str(mask_path), cv2.IMREAD_UNCHANGED)
        mask = (mask[..., 0] if mask.ndim == 3 else mask) > 0
        t = time.perf_counter()
        res = predict_image(predictor, depth, meta, post, K, None, 0.0, FLIPS if args.flips else ((),), hand=hand)
        times.append(time.perf_counter() - t)
        rects = res["rects"][: args.top_k]
        classes = [classify(r[0], r[1], depth, mask, args.border_px, args.edge_window, args.edge_step_m) for r in rects]
        if classes:
            top1[classes[0]] += 1
        for c in classes:
            topk[c] += 1
        missing_k += args.top_k - len(classes)
        q = ", ".join(f"{g['quality']:.2f}" for g in res["grasps"][: args.top_k])
        lines.append(f"  {depth_path.name}: top-{args.top_k} {' '.join(classes) or 'none'} (q {q}); scale {res['scale'][0]:.3f}")
        tiles.append(overlay_tile(depth, mask, rects, classes, f"{depth_path.stem}: {classes[0] if classes else 'none'}"))
    n = len(pairs)
    lines.append(
        f"top-1 on object: {top1['object']} of {n}; on the border: {top1['border']}; on a depth edge off the object: "
        f"{top1['edge']}; on other background: {top1['background']}; no grasp: {n - sum(top1.values())}"
    )
    lines.append(
        f"top-{args.top_k} on object: {topk['object']} of {args.top_k * n}; on the border: {topk['border']}; on a depth edge off "
        f"the object: {topk['edge']}; on other background: {topk['background']}; not proposed: {missing_k}"
    )
    lines.append(f"predict time per image (incl. resize, hole filling, post-processing): median {1000 * float(np.median(times)):.1f} ms")
    for line in lines:
        print(line)
    if args.sheet:
        from bingrasp.common.png import write_png

        write_png(args.sheet, contact_sheet(tiles), channel_order="bgr")
        print(f"overlays: {args.sheet} (green on the object, red border, orange depth edge, magenta background; blue: object mask)")
    if args.json:
        from bingrasp.common.atomic import write_json_atomic

        write_json_atomic(
            args.json,
            {
                "images_dir": str(args.images),
                "images": n,
                "top_k": args.top_k,
                "top1": top1,
                "topk": topk,
                "not_proposed": missing_k,
                "hand_check": hand is not None,
                "median_ms": 1000 * float(np.median(times)),
            },
        )
    if args.record:
        from results_md import record

        record(f"real depth{': ' + args.label if args.label else ''}", lines)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
