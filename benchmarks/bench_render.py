"""Seconds per annotated bin scene, split by stage, for three render settings; memory over many scenes.

    .venv/bin/python benchmarks/bench_render.py [--scenes 2] [--memory-scenes 20 200] [--skip-eevee] [--only cycles8]

Scenes: 640x480 (L515 preset), 8 objects of the built-in library, 20 flips and 2
crumpled papers. Settings: Cycles 32 samples + denoising ("final"), Cycles 8 samples
+ fast denoising ("quick"), EEVEE 16 samples. Printed per setting: mean seconds of
compose, physics, depth+masks, reachability, render (the bare RGB render) and write;
the ratio whole scene / bare render (target <= 1.2) and depth+masks / render
(target < 5 %). Memory: resident MB after N scenes in one process (labels only plus a
tiny Cycles render, so 200 scenes take a few minutes) and the growth between the
first and the last figure (target < 10 %).

Timings on a shared 2-core machine are pessimistic; compare the ratios.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "headless"))
from generate import _bootstrap  # noqa: E402

_bootstrap()

from bingrasp.addon.generator import STAGES, generate_scene, prepare_run  # noqa: E402
from bingrasp.headless.cli import resident_mb  # noqa: E402
from bingrasp.scene.builtin_library import ensure_builtin_library  # noqa: E402
from bingrasp.scene.config import load_config  # noqa: E402

SCENE = [
    "camera.intrinsics='realsense_l515'",
    "objects.total_count=[8, 8]",
    "objects.count_per_object=[2, 4]",
    "packaging.flips_count=[20, 20]",
    "packaging.crumpled_count=[2, 2]",
]
SETTINGS = {
    "cycles32+denoise": ["render.preset='final'"],
    "cycles8 fast (quick)": ["render.preset='quick'"],
    "eevee16": ["render.preset='eevee'"],
}


def run_setting(name, overrides, scenes, work: Path, library: Path):
    cfg = load_config(None, SCENE + overrides)
    ctx = prepare_run(cfg, library, work / name.split()[0], run_seed=123)
    rows = []
    for i in range(scenes):
        rows.append(generate_scene(ctx, i, force=True).timings)
    mean = {k: sum(r[k] for r in rows) / len(rows) for k in STAGES}
    total = sum(mean.values())
    render = mean["render"]
    print(f"\n{name}: {scenes} scene(s), mean seconds per scene")
    print("  " + "  ".join(f"{k} {mean[k]:.3f}" for k in STAGES) + f"  total {total:.2f}")
    print(f"  whole scene / bare render = {total / render:.3f}   (target <= 1.2)")
    print(f"  depth+masks / render      = {100 * mean['depth_masks'] / render:.2f} %   (target < 5 %)")
    print(f"  overhead (all but render) = {100 * (total - render) / render:.1f} % of the render")
    return mean


def run_memory(checkpoints, work: Path, library: Path):
    cfg = load_config(None, SCENE + ["render.samples=1", "render.denoise=false", "camera.resolution_scale=0.25"])
    ctx = prepare_run(cfg, library, work / "memory", run_seed=7)
    marks, start = {}, time.perf_counter()
    for i in range(max(checkpoints)):
        generate_scene(ctx, i, force=True)
        if i + 1 in checkpoints:
            marks[i + 1] = resident_mb()
            print(f"  after {i + 1:4d} scenes: RSS {marks[i + 1]:.0f} MB  ({time.perf_counter() - start:.0f} s)", flush=True)
    first, last = marks[min(marks)], marks[max(marks)]
    print(f"  growth {min(marks)} -> {max(marks)} scenes: {100 * (last - first) / first:+.1f} %   (target < 10 %)")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenes", type=int, default=2, help="scenes per render setting (default 2)")
    p.add_argument("--memory-scenes", type=int, nargs="*", default=[20, 200], help="RSS checkpoints (default 20 200; none: skip)")
    p.add_argument("--skip-eevee", action="store_true", help="EEVEE is slow on software OpenGL")
    p.add_argument(
        "--only",
        choices=[name.split()[0] for name in SETTINGS],
        action="append",
        default=[],
        help="run only this render setting (repeatable; default: all)",
    )
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_render_") as tmp:
        work = Path(tmp)
        library = ensure_builtin_library(work / "library")
        if args.memory_scenes:  # first: EEVEE alone takes the process to ~1.6 GB (PLATFORM-NOTES)
            print("resident memory in one process")
            run_memory(sorted(args.memory_scenes), work, library)
        for name, overrides in SETTINGS.items():
            if args.skip_eevee and name.startswith("eevee"):
                continue
            if args.only and name.split()[0] not in args.only:
                continue
            run_setting(name, overrides, args.scenes, work, library)


if __name__ == "__main__":
    main()
