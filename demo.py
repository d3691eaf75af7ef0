"""The built-in end-to-end job: ``python -m bingrasp`` (what ``scripts/demo.sh`` runs).

Each stage runs the project's own command line in a subprocess (argument lists, no
shell), so the demo exercises exactly what users and render farms run:

1. grasp simulation of the built-in objects -> ``OUT/library`` and its report
2. bin scenes rendered in Blender (bpy module) -> ``OUT/dataset``
3. statistics, bias warnings and pictures of the dataset -> ``OUT/dataset/report``
4. GG-CNN training and evaluation -> ``OUT/model``
5. the network on real depth images (where its grasps land) -> ``OUT/realdepth``
6. closed-loop picking in PyBullet: GG-CNN against the highest point, each alone and with the
   hand-room check -> ``OUT/picking``

``--preset`` sets the scale: quick (the default, 10 to 14 min on 2 cores), paper (the paper's
demonstration: 9 objects, 525 depth images) or large (60 objects, 2,000 scenes); a scale flag given wins.

Every stage skips work that is already complete, so a rerun after an interruption
continues where it stopped. A failed stage is reported and the demo goes on with the
stages that do not depend on it.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent
QUICK_BUILTINS = ("cube", "pyramid", "ring", "cylinder", "box", "sphere")
# the development images beside a checkout (../shared/realdepth); a user's clone passes --real-depth DIR
DEFAULT_REAL_DEPTH = ROOT.parent / "shared" / "realdepth" / "primesense_single_object"


@dataclass
class Stage:
    """One step of the demo: a command line and the stages it needs."""

    name: str
    argv: list
    needs: tuple = ()
    # a failed run that still left usable output (e.g. all scenes but a few): later stages go on with it
    usable: Callable[[], bool] | None = None


@dataclass(frozen=True)
class DemoPreset:
    """The scale of a demo run: objects, scenes, training and picking rounds (each flag given wins)."""

    procedural: int  # generated objects beside the six built-ins
    scenes: int
    train_preset: str  # python -m bingrasp.model train --preset
    picking_rounds: int
    about: str


PRESETS = {
    "quick": DemoPreset(6, 72, "quick", 12, "12 objects, 72 scenes: 10 to 14 min on 2 cores"),
    # the paper's demonstration: 9 objects, 525 depth images, well over 176,000 grasp candidates checked in them
    "paper": DemoPreset(3, 525, "scaled", 20, "the paper's scale: 9 objects, 525 scenes"),
    "large": DemoPreset(54, 2000, "scaled", 30, "60 objects, 2,000 scenes"),
}


def resolve_preset(args) -> argparse.Namespace:
    """``args`` with every scale option not given on the command line taken from ``--preset``."""
    preset = PRESETS[args.preset]
    for name in ("procedural", "scenes", "picking_rounds"):
        if getattr(args, name) is None:
            setattr(args, name, getattr(preset, name))
    args.train_preset = preset.train_preset
    return args


def build_stages(out: Path, args) -> list[Stage]:
    py = sys.executable
    library, dataset, model, picking = out / "library", out / "dataset", out / "model", out / "picking"
    objects = [f"builtin:{name}" for name in QUICK_BUILTINS] + ([f"procedural:{args.procedural}@{args.seed}"] if args.procedural else [])
    real_depth = real_depth_stages(args.real_depth, model, out / "realdepth") if args.real_depth else []
    return [
        Stage(
            "simulate",
            [
                py,
                "-m",
                "bingrasp.sim",
                "run",
                *objects,
                "--preset",
                "quick",
                "--out",
                str(library),
                "--workers",
                str(args.workers),
                "--seed",
                str(args.seed),
            ],
        ),
        Stage("sim report", [py, "-m", "bingrasp.sim", "report", str(library)], needs=("simulate",)),
        Stage(
            "render scenes",
            [
                py,
                str(ROOT / "headless" / "generate.py"),
                "--library",
                str(library),
                "--out",
                str(dataset),
                "--scenes",
                str(args.scenes),
                "--seed",
                str(args.seed),
                "--preset",
                args.render_preset,
                # shallow Euro containers like the picking benchmark's: the 204 mm palm leaves few executable grasps in deep bins
                "--scene-preset",
                "shallow",
            ],
            needs=("simulate",),
            usable=lambda: indexed_scenes(dataset) > 0,
        ),
        Stage("dataset report", [py, "-m", "bingrasp.dataset", "report", str(dataset)], needs=("render scenes",)),
        Stage(
            "train",
            [py, "-m", "bingrasp.model", "train", str(dataset), "--out", str(model), "--preset", args.train_preset],
            needs=("render scenes",),
        ),
        Stage("evaluate", [py, "-m", "bingrasp.model", "evaluate", str(model), str(dataset)], needs=("train",)),
        *real_depth,
        Stage(
            "picking",
            [
                py,
                "-m",
                "bingrasp.picking",
                "bench",
                "--checkpoint",
                str(model),
                "--dataset",
                str(dataset),
                "--rounds",
                str(args.picking_rounds),
                "--objects",
                "5",
                # the network alone and with the hand clearance check against the highest point alone and with the same check
                # (python -m bingrasp.picking bench --planners random random+clearance adds the random baselines)
                "--planners",
                "ggcnn",
                "ggcnn+clearance",
                "highest",
                "highest+clearance",
                "--seed",
                str(args.seed),
                "--workers",
                str(args.workers),
                "--out",
                str(picking),
            ],
            needs=("train",),
        ),
    ]


def real_depth_stages(images: Path, model: Path, out: Path) -> list[Stage]:
    """The trained network on real depth images: as it comes (``out``), and keeping only the grasps the Panda hand can
    execute in the image (``out/hand_check``, predict --hand-check)."""

    def bench(folder: Path, *extra: str) -> list[str]:
        script = ROOT / "benchmarks" / "bench_realdepth.py"
        return [sys.executable, str(script), "--images", str(images), "--model", str(model), *extra,
                "--sheet", str(folder / "overlays.png"), "--json", str(folder / "summary.json")]  # fmt: skip

    return [
        Stage("real depth", bench(out), needs=("train",)),
        Stage(HAND_STAGE, bench(out / "hand_check", "--hand-check"), needs=("train",)),
    ]


def indexed_scenes(dataset: Path) -> int:
    """Scenes in a dataset's SQLite index (0 where there is none yet)."""
    import sqlite3

    from .common.dataset_index import INDEX_NAME

    db = dataset / INDEX_NAME
    if not db.is_file():
        return 0
    with sqlite3.connect(db) as conn:
        return conn.execute("select count(*) from scenes").fetchone()[0]


def run_stage(stage: Stage) -> tuple[bool, float]:
    """Run one stage, streaming its output; returns (ok, seconds)."""
    print(f"\n=== {stage.name}: {' '.join(Path(a).name if i == 0 else str(a) for i, a in enumerate(stage.argv))}", flush=True)
    start = time.monotonic()
    proc = subprocess.run(stage.argv, cwd=ROOT.parent, check=False)
    return proc.returncode == 0, time.monotonic() - start


PARTIAL = "PARTIAL"  # a stage that failed in part and left usable output
NOT_GIVEN = "not run (no real depth images: pass --real-depth DIR)"
HAND_STAGE = "real depth+hand"  # the real-depth stage with predict --hand-check

HIGHLIGHTS = (
    "library/report/success_overall.png",
    "library/report/summary.md",
    "dataset/report/pictures/contact_sheet.png",
    "dataset/report/report.html",
    "model/curves.png",
    "model/evaluation/overlays",
    "realdepth/overlays.png",
    "realdepth/hand_check/overlays.png",
    "picking/attempts.png",
    "picking/results.md",
)


def highlights(out: Path) -> list[Path]:
    """The pictures and pages worth opening first, where they exist."""
    found = []
    for rel in HIGHLIGHTS:
        path = out / rel
        if path.is_dir():
            found += sorted(path.glob("*.png"))[:1]
        elif path.is_file():
            found.append(path)
    return found


def figures(out: Path) -> list[str]:
    """Short lines with the headline numbers of each stage's outputs (what exists)."""
    import json
    import sqlite3

    lines = []
    index = out / "library" / "index.json"
    if index.is_file():
        objects = json.loads(index.read_text())["objects"]
        grasps = sum(o["num_grasps"] for o in objects)
        quality = [o["mean_quality"] for o in objects if o.get("mean_quality") is not None]
        lines.append(f"grasp library: {len(objects)} objects, {grasps} grasps, mean quality {sum(quality) / max(len(quality), 1):.2f}")
    db = out / "dataset" / "index.sqlite"
    if db.is_file():
        with sqlite3.connect(db) as conn:
            scenes = conn.execute("select count(*) from scenes").fetchone()[0]
            total, reachable = conn.execute("select count(*), coalesce(sum(reachable), 0) from grasps").fetchone()
        lines.append(f"dataset: {scenes} scenes, {total} grasps checked, {reachable} reachable")
    summary = out / "model" / "evaluation" / "summary.json"
    if summary.is_file():
        doc = json.loads(summary.read_text())
        parts = []
        for key, label in (
            ("image_wise", "validation scenes"),
            ("object_wise", f"held-out objects {', '.join(doc.get('heldout_objects', []))}"),
        ):
            if key in doc:
                d = doc[key]
                parts.append(f"{label}: top-1 {100 * d['top1']:.0f} %, top-5 {100 * d['top5']:.0f} % of {d['images']} images")
        lines.append("GG-CNN IoU accuracy: " + "; ".join(parts))
    for summary, label in ((out / "realdepth" / "summary.json", ""), (out / "realdepth" / "hand_check" / "summary.json", ", hand check")):
        if summary.is_file():
            lines.append(real_depth_line(json.loads(summary.read_text()), label))
    table = out / "picking" / "results.md"
    if table.is_file():
        lines.append("picking benchmark (the outcome counts are in results.md):")
        text = table.read_text().split("## What happened")[0]  # the figures and the scene-by-scene comparison
        lines += ["  " + line for line in text.splitlines() if line.startswith("|")]
    return lines


def real_depth_line(doc: dict, label: str) -> str:
    """One line of a bench_realdepth.py summary: where the top-1 and top-k grasps landed."""
    n, k, top1 = doc["images"], doc["top_k"], doc["top1"]
    return (
        f"real depth ({doc['images_dir']}{label}): top-1 grasp on the object in {top1['object']} of {n} images "
        f"(border {top1['border']}, depth edge {top1['edge']}, other background {top1['background']}); "
        f"top-{k} on the object {doc['topk']['object']} of {k * n}"
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bingrasp", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("outputs/demo"), help="output folder (default: outputs/demo)")
    parser.add_argument(
        "--preset",
        choices=tuple(PRESETS),
        default="quick",
        help="scale of the run: " + "; ".join(f"{name}: {p.about}" for name, p in PRESETS.items()) + " (default: quick)",
    )
    # quick: 72 shallow-carrier scenes, enough top-down grasps (about 5,800) for the network to learn from within the demo's time
    parser.add_argument("--scenes", type=int, default=None, help="scenes to render (default: the preset's, quick 72)")
    parser.add_argument(
        "--workers", type=int, default=2, help="worker processes of the grasp simulation and the picking benchmark (default: 2)"
    )
    parser.add_argument("--seed", type=int, default=0, help="run seed (default: 0)")
    # quick: 12 rounds of 5 objects for each of the four planners and two modes (the largest stage); more rounds narrow the 95 % intervals
    parser.add_argument(
        "--picking-rounds",
        type=int,
        default=None,
        help="rounds per mode and planner of the picking benchmark (default: the preset's, quick 12)",
    )
    # the network learns from depth; RGB only makes the pictures, and Workbench draws them in a fraction of Cycles' time
    parser.add_argument(
        "--render-preset",
        choices=("preview", "quick", "final", "eevee", "labels"),
        default="preview",
        help="RGB render preset of the scenes (default: preview, Workbench; quick: Cycles 8 samples)",
    )
    parser.add_argument(
        "--procedural",
        type=int,
        default=None,
        help="generated objects simulated beside the six built-ins (default: the preset's, quick 6; 0: none)",
    )
    parser.add_argument(
        "--real-depth",
        type=Path,
        default=DEFAULT_REAL_DEPTH if DEFAULT_REAL_DEPTH.is_dir() else None,
        help="folder of real depth images with object masks (depth_N.npy or .png, segmask_N.png, intrinsics.json) "
        "to run the trained network on (default: ../shared/realdepth/primesense_single_object where it exists)",
    )
    args = resolve_preset(parser.parse_args(argv))
    for name in ("scenes", "workers", "picking_rounds"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} {getattr(args, name)}: must be at least 1")
    if args.procedural < 0 or args.seed < 0:
        parser.error("--procedural and --seed must not be negative")
    if args.real_depth is not None and not args.real_depth.is_dir():
        parser.error(f"--real-depth {args.real_depth}: not a folder; give one with depth_N.npy, segmask_N.png and intrinsics.json")
    out = args.out.expanduser().resolve()
    out.mkdir(parents=True, exist_ok=True)

    results: dict[str, tuple[str, float]] = {}
    for stage in build_stages(out, args):
        missing = [n for n in stage.needs if results.get(n, ("",))[0] not in ("ok", PARTIAL)]
        if missing:
            results[stage.name] = (f"skipped (needs {', '.join(missing)})", 0.0)
            continue
        ok, seconds = run_stage(stage)
        results[stage.name] = ("ok" if ok else PARTIAL if stage.usable and stage.usable() else "FAILED", seconds)
        if results[stage.name][0] == PARTIAL:
            print(f"{stage.name}: failed in part (see above); the next stages go on with what it wrote", flush=True)

    if args.real_depth is None:  # an optional stage without its input: said, and no failure
        results["real depth"] = (NOT_GIVEN, 0.0)
    print("\n=== summary")
    for name, (status, seconds) in results.items():
        print(f"  {name:<15} {status:<10} {seconds:7.1f} s")
    if any(status == PARTIAL for status, _ in results.values()):
        print(f"  ({PARTIAL}: the stage's own lines above name what failed; the stages after it used the rest)")
    for line in figures(out):
        print(line)
    pics = highlights(out)
    if pics:
        print("open these:")
        for pic in pics:
            print(f"  {pic}")
    print(f"outputs: {out}")
    return 0 if all(status in ("ok", NOT_GIVEN) for status, _ in results.values()) else 1
