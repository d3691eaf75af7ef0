"""The built-in end-to-end job: ``python -m bingrasp`` (what ``scripts/demo.sh`` runs).

Each stage runs the project's own command line in a subprocess (argument lists, no
shell), so the demo exercises exactly what users and render farms run:

1. grasp simulation of the built-in objects -> ``OUT/library`` and its report
2. bin scenes rendered in Blender (bpy module) -> ``OUT/dataset``
3. exports, statistics and pictures of the dataset -> ``OUT/dataset/report``
4. GG-CNN training and evaluation -> ``OUT/model``

Every stage skips work that is already complete, so a rerun after an interruption
continues where it stopped. A failed stage is reported and the demo goes on with the
stages that do not depend on it.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent


@dataclass
class Stage:
    """One step of the demo: a command line and the stages it needs."""

    name: str
    argv: list
    needs: tuple = ()
    outputs: list = field(default_factory=list)


def build_stages(out: Path, args) -> list[Stage]:
    py = sys.executable
    library, dataset, model = out / "library", out / "dataset", out / "model"
    return [
        Stage("simulate", [py, "-m", "bingrasp.sim", "run", "--preset", "quick", "--out", str(library), "--workers", str(args.workers), "--seed", str(args.seed)]),
        Stage("sim report", [py, "-m", "bingrasp.sim", "report", str(library)], needs=("simulate",), outputs=[library / "report"]),
        Stage(
            "render scenes",
            [py, str(ROOT / "headless" / "generate.py"), "--library", str(library), "--out", str(dataset), "--scenes", str(args.scenes), "--seed", str(args.seed), "--preset", "quick"],
            needs=("simulate",),
        ),
        Stage("dataset report", [py, "-m", "bingrasp.dataset", "stats", str(dataset)], needs=("render scenes",), outputs=[dataset / "report"]),
        Stage("pictures", [py, "-m", "bingrasp.dataset", "pictures", str(dataset)], needs=("render scenes",), outputs=[dataset / "pictures"]),
        Stage("train", [py, "-m", "bingrasp.model", "train", str(dataset), "--out", str(model), "--preset", "quick", "--seed", str(args.seed)], needs=("render scenes",)),
        Stage("evaluate", [py, "-m", "bingrasp.model", "evaluate", str(model), str(dataset)], needs=("train",), outputs=[model / "evaluation"]),
    ]


def run_stage(stage: Stage, log_dir: Path) -> tuple[bool, float]:
    """Run one stage, streaming its output; returns (ok, seconds)."""
    print(f"\n=== {stage.name}: {' '.join(Path(a).name if i == 0 else str(a) for i, a in enumerate(stage.argv))}", flush=True)
    start = time.monotonic()
    proc = subprocess.run(stage.argv, cwd=ROOT.parent, check=False)
    return proc.returncode == 0, time.monotonic() - start


def pictures_under(paths: list[Path]) -> list[Path]:
    found = []
    for path in paths:
        if path.is_dir():
            found += sorted(path.rglob("*.png"))[:6]
    return found


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bingrasp", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("outputs/demo"), help="output folder (default: outputs/demo)")
    parser.add_argument("--scenes", type=int, default=12, help="scenes to render (default: 12)")
    parser.add_argument("--workers", type=int, default=2, help="simulation worker processes (default: 2)")
    parser.add_argument("--seed", type=int, default=0, help="run seed (default: 0)")
    args = parser.parse_args(argv)
    out = args.out.expanduser().resolve()
    out.mkdir(parents=True, exist_ok=True)

    results: dict[str, tuple[str, float]] = {}
    for stage in build_stages(out, args):
        missing = [n for n in stage.needs if results.get(n, ("",))[0] != "ok"]
        if missing:
            results[stage.name] = (f"skipped (needs {', '.join(missing)})", 0.0)
            continue
        ok, seconds = run_stage(stage, out)
        results[stage.name] = ("ok" if ok else "FAILED", seconds)

    print("\n=== summary")
    for name, (status, seconds) in results.items():
        print(f"  {name:<15} {status:<10} {seconds:7.1f} s")
    stages = build_stages(out, args)
    pics = pictures_under([p for s in stages for p in s.outputs])
    if pics:
        print("pictures:")
        for pic in pics:
            print(f"  {pic}")
    print(f"outputs: {out}")
    return 0 if all(status == "ok" for status, _ in results.values()) else 1
