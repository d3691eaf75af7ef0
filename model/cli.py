"""``python -m bingrasp.model {train,evaluate,predict,export,synth}``: the command line.

torch is imported only by the subcommands that need it, so ``--help`` and ``synth``
start fast.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from .backends import BACKENDS
from .config import PRESETS, ConfigError, TrainConfig, add_config_arguments, load_config, overrides_from_args

BACKEND_CHOICES = BACKENDS


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m bingrasp.model", description="GG-CNN on bingrasp data: train, evaluate, predict.")
    p.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = p.add_subparsers(dest="command", required=True)

    t = sub.add_parser("train", help="train a GG-CNN on a dataset", formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    t.add_argument("dataset", type=Path, help="bingrasp dataset folder (with scenes/)")
    t.add_argument("--out", type=Path, required=True, help="model folder to write (weights, config, split, curves)")
    t.add_argument("--preset", default="default", choices=sorted(PRESETS), help="starting settings (quick: a few minutes on 2 cores)")
    t.add_argument("--config", type=Path, help="TOML file with a [train] table")
    t.add_argument("--resume", action="store_true", help="continue a run that stopped at its time limit (interrupted runs continue anyway)")
    t.add_argument("--restart", action="store_true", help="discard what --out holds and train from scratch")
    t.add_argument("--no-progress", action="store_true", help="no progress bars")
    add_config_arguments(t)

    e = sub.add_parser(
        "evaluate", help="rectangle-metric accuracy of a trained model", formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    e.add_argument("model", type=Path, help="model folder (or model.pt / model.json)")
    e.add_argument("dataset", type=Path, nargs="?", help="dataset (default: the one the model was trained on)")
    e.add_argument("--split", default="val", choices=["val", "train", "all"], help="scenes for the image-wise figure")
    e.add_argument("--out", type=Path, help="report folder (default MODEL/evaluation, MODEL/evaluation_<split> for other splits)")
    e.add_argument("--top-k", type=int, default=5)
    e.add_argument(
        "--backend", default="fused", choices=BACKEND_CHOICES, help="fused: exact fp32 (channels_last for networks other than GG-CNN)"
    )
    e.add_argument("--compare-backend", choices=BACKEND_CHOICES, help="also evaluate with this backend and print the difference")
    e.add_argument("--device", default="auto", help="auto: a CUDA GPU when there is one, else the CPU")
    e.add_argument("--threads", type=int, default=0)
    e.add_argument("--overlays", type=int, default=8, help="overlay pictures to write (0: none)")
    e.add_argument("--min-quality", type=float, help="ground truth: drop grasps below this quality (default: as trained)")
    e.add_argument("--all-grasps", action="store_true", help="ground truth: unreachable grasps count too")
    e.add_argument("--no-progress", action="store_true")

    r = sub.add_parser("predict", help="top-k grasps on depth images", formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    r.add_argument(
        "depth",
        type=Path,
        nargs="+",
        help="depth images, (H, W) or (H, W, 1): 16-bit .png (mm), .npy (float m or integer mm), .exr, .tif/.tiff",
    )
    r.add_argument("--model", type=Path, required=True)
    r.add_argument("--out", type=Path, default=Path("predictions"))
    r.add_argument("--top-k", type=int, default=5)
    r.add_argument("--png-scale", type=float, default=0.001, help="metres per count of integer images (0.001 = mm)")
    r.add_argument(
        "--intrinsics",
        help="'fx,fy,cx,cy[,width,height]' or a JSON with K (a scene annotation works): the image is brought to "
        "the training pixel density and grasps get camera-frame poses",
    )
    r.add_argument("--workspace", help="pixel box 'x0,y0,x1,y1' or a mask file (.png/.npy, non-zero inside): grasps only there")
    r.add_argument("--flips", action="store_true", help="average the heads over the image and its three mirror images")
    r.add_argument(
        "--hand-check",
        action="store_true",
        help="keep only grasps the Panda hand can execute, coming down the optical axis without touching a surface seen in "
        "the image (the picking benchmark's +clearance check; needs --intrinsics)",
    )
    r.add_argument("--depth-offset", type=float, default=0.0, help="metres added to the surface depth for the grasp origin")
    r.add_argument(
        "--backend",
        default=None,
        choices=BACKEND_CHOICES,
        help="default: bf16 where the hardware does bf16 natively, else fused (fp32; channels_last for networks other than GG-CNN)",
    )
    r.add_argument("--device", default="auto", help="auto: a CUDA GPU when there is one, else the CPU")
    r.add_argument("--threads", type=int, default=0)
    r.add_argument("--no-overlay", action="store_true")
    r.add_argument("--no-progress", action="store_true")

    x = sub.add_parser(
        "export", help="export a model to TorchScript (frozen) and/or ONNX", formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    x.add_argument("model", type=Path)
    x.add_argument("--format", choices=["torchscript", "onnx", "both"], default="both")
    x.add_argument("--size", type=int, nargs=2, default=[300, 300], metavar=("H", "W"), help="example input size")

    s = sub.add_parser(
        "synth",
        help="write a small synthetic dataset (boxes and cylinders on a plane, seen from above; "
        "the top_down_plane preset of scene/synthetic.py)",
    )
    s.add_argument("out", type=Path)
    s.add_argument("--scenes", type=int, default=12)
    s.add_argument("--width", type=int, default=640)
    s.add_argument("--height", type=int, default=480)
    s.add_argument("--focal", type=float, default=615.0, help="focal length in pixels")
    s.add_argument("--seed", type=int, default=0)
    return p


def _train(args) -> int:
    from .train import train

    cfg = load_config(args.preset, args.config, overrides_from_args(args))
    report = train(args.dataset, args.out, cfg, resume=args.resume, restart=args.restart, progress=not args.no_progress)
    best = report["best"]
    if best is None:
        print("no epoch finished")
        return 1
    k = cfg.top_k
    pct = lambda v: "n/a" if v is None else f"{100 * v:.1f} %"  # noqa: E731
    print(f"model: {report['out']} (best epoch {best['epoch'] + 1}{', already trained' if report['skipped'] else ''})")
    print(
        f"validation IoU accuracy, image-wise ({best['val_images']} val scenes): top-1 {pct(best['val_top1'])}, top-{k} {pct(best['val_topk'])}"
    )
    print(
        f"validation IoU accuracy, held-out objects {report['heldout_objects']} ({best['heldout_images']} instances): "
        f"top-1 {pct(best['heldout_top1'])}, top-{k} {pct(best['heldout_topk'])}"
    )
    return 0


def _evaluate(args) -> int:
    import dataclasses

    from .checkpoint import load_model
    from .data import SceneCache, list_scenes
    from .depth_io import Normaliser
    from .engine import Predictor, set_threads
    from .evaluate import evaluate_scenes, format_summary, write_report
    from .postprocess import PostprocessConfig
    from .splits import read_split
    from .train import grasp_filter

    set_threads(args.threads)
    model, meta = load_model(args.model)
    folder = args.model if args.model.is_dir() else args.model.parent
    split = read_split(folder)
    dataset = args.dataset or Path(meta["dataset"])
    trained = TrainConfig.from_saved(meta.get("train", {}), str(folder / "model.json"))
    filt = grasp_filter(trained)
    filt = dataclasses.replace(
        filt,
        reachable_only=filt.reachable_only and not args.all_grasps,
        min_quality=filt.min_quality if args.min_quality is None else args.min_quality,
    )
    infos = list_scenes(dataset)
    ids = {s.scene_id for s in infos}
    wanted = {"val": split["val_scenes"], "train": split["train_scenes"], "all": sorted(ids)}[args.split]
    chosen = [s for s in wanted if s in ids]
    if len(chosen) < len(wanted):
        print(
            f"warning: {len(wanted) - len(chosen)} of the {len(wanted)} {args.split} scenes of the split are not in {dataset}; "
            "evaluating another dataset? use --split all",
            file=sys.stderr,
        )
    heldout = split["heldout_objects"]
    held_scenes = sorted(s.scene_id for s in infos if set(s.objects) & set(heldout))
    cache = SceneCache(infos, filt)
    saved = {k: v for k, v in meta.get("postprocess", {}).items() if k in {f.name for f in dataclasses.fields(PostprocessConfig)}}
    post = PostprocessConfig(**{**saved, "top_k": args.top_k})
    norm = Normaliser(meta["normalisation"]["mode"], meta["normalisation"].get("offset_m", 0.0))
    out = args.out or folder / ("evaluation" if args.split == "val" else f"evaluation_{args.split}")
    backends = [args.backend] + ([args.compare_backend] if args.compare_backend else [])
    summaries = {}
    for i, backend in enumerate(backends):
        predictor = Predictor(model, backend=backend, device=args.device, input_scale=meta.get("input_scale", 1.0))
        common = dict(normaliser=norm, width_scale=meta["width_scale_px"], post=post, progress=not args.no_progress)
        res = evaluate_scenes(
            predictor, cache, chosen, overlay_dir=out / "overlays" if i == 0 else None, max_overlays=args.overlays, **common
        )
        held = evaluate_scenes(predictor, cache, held_scenes, heldout_objects=heldout, image_wise=False, **common)
        res.object_wise, res.rows = held.object_wise, res.rows + held.rows
        s = write_report(
            out if i == 0 else out / f"backend_{backend}",
            res,
            {
                "model": str(args.model),
                "dataset": str(dataset),
                "split": args.split,
                "backend": backend,
                "top_k": args.top_k,
                "heldout_objects": heldout,
                "scenes": len(chosen),
            },
            ks=(1, args.top_k),
        )
        summaries[backend] = s
        print(f"[{backend}] {args.split} scenes: {len(chosen)}, held-out objects: {heldout or 'none'}")
        print(format_summary(s, args.top_k))
    if len(backends) == 2:
        a, b = (summaries[k] for k in backends)
        for part in ("image_wise", "object_wise"):
            if a[part].get("images"):
                print(f"{part}: top-1 difference {backends[1]} - {backends[0]}: {100 * (b[part]['top1'] - a[part]['top1']):+.1f} points")
    print(f"report: {out}/summary.json, {out}/per_image.csv, overlays in {out}/overlays")
    return 0


def _predict(args) -> int:
    from .engine import keep_freed_memory, set_threads
    from .hand_check import NEEDS_INTRINSICS
    from .predict import FLIPS, Intrinsics, predict_files

    set_threads(args.threads)
    keep_freed_memory()  # a command's own process: activations stay mapped between images (model/engine.py)
    try:
        K = Intrinsics.parse(args.intrinsics) if args.intrinsics else None
    except ValueError as exc:
        raise SystemExit(f"--intrinsics: {exc}") from None
    if args.hand_check and K is None:
        raise SystemExit(f"--hand-check: {NEEDS_INTRINSICS}; give them with --intrinsics")
    hand = None
    if args.hand_check:
        from ..scene.hand_room import HandShape

        hand = HandShape()  # the Panda hand's parts (sim/gripper.py PANDA)
    results = predict_files(
        args.model,
        args.depth,
        args.out,
        backend=args.backend,
        device=args.device,
        top_k=args.top_k,
        png_scale_m=args.png_scale,
        intrinsics=K,
        depth_offset_m=args.depth_offset,
        workspace=args.workspace,
        overlay=not args.no_overlay,
        progress=not args.no_progress,
        flips=FLIPS if args.flips else ((),),
        hand=hand,
    )
    failed = 0
    for r in results:
        if "error" in r:
            failed += 1
            print(f"error: {r['error']}", file=sys.stderr)
            continue
        for note in r.get("notes", []):
            print(f"{r['image']}: {note}")
        best = r["grasps"][0] if r["grasps"] else None
        line = (
            "no grasp above threshold"
            if best is None
            else (
                f"best q={best['quality']:.2f} at ({best['center_px'][0]:.1f}, {best['center_px'][1]:.1f}) px, "
                f"angle {best['angle_rad']:+.2f} rad, width {best['width_px']:.1f} px"
            )
        )
        print(f"{r['image']}: {len(r['grasps'])} grasps; {line}")
    print(f"wrote {len(results) - failed} prediction file(s) to {args.out}" + (f"; {failed} refused (see above)" if failed else ""))
    return 1 if failed else 0


def _export(args) -> int:
    import torch

    from ..common.atomic import write_bytes_atomic
    from .checkpoint import load_model
    from .engine import export_onnx, torchscript_module

    model, meta = load_model(args.model)
    folder = args.model if args.model.is_dir() else args.model.parent
    if args.format in ("torchscript", "both"):
        import io

        buf = io.BytesIO()
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            torch.jit.save(torchscript_module(model, tuple(args.size), model.multiple), buf)
        path = write_bytes_atomic(folder / "model.torchscript.pt", buf.getvalue())
        print(f"wrote {path}")
    if args.format in ("onnx", "both"):
        path = write_bytes_atomic(folder / "model.onnx", export_onnx(model, tuple(args.size), getattr(model, "multiple", 1)))
        print(f"wrote {path} (input 'depth' (B, 1, H, W), H and W multiples of {model.multiple})")
    return 0


def _synth(args) -> int:
    from tqdm import tqdm

    from ..scene.dataset_writer import DatasetStoreError
    from ..scene.synthetic import make_dataset, top_down_plane

    cfg = top_down_plane(scenes=args.scenes, width=args.width, height=args.height, focal_px=args.focal, seed=args.seed)
    try:
        out = make_dataset(args.out, cfg, progress=lambda it: tqdm(it, desc="synthetic scenes", unit="scene"))
    except DatasetStoreError as err:
        raise ValueError(str(err)) from None
    print(f"synthetic dataset: {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    handler = {"train": _train, "evaluate": _evaluate, "predict": _predict, "export": _export, "synth": _synth}[args.command]
    try:
        return handler(args)
    except (ConfigError, FileNotFoundError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
