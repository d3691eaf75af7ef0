"""Does the demo's network beat the heuristics whatever its training seed and arithmetic?

    .venv/bin/python benchmarks/bench_seeds.py --dataset outputs/demo/dataset --work runs/seeds --record
    .venv/bin/python benchmarks/bench_seeds.py --dataset D --work W --seeds 0 --precisions fp32    # one run

For each training seed and precision (``fp32``, ``bf16``: ``model train --precision``) a GG-CNN is trained on the
dataset with the demo's preset (``quick``; ``--train-config``: a [train] TOML over it) into
``WORK/{precision}_s{seed}/model``; then the real-depth benchmark (bench_realdepth.py on ``--real-depth``), the
picking benchmark on the demo's scene bins (``--rounds`` rounds, seed 0, ``ggcnn`` and ``ggcnn+clearance``) and on
``--fresh-rounds`` fresh rounds (``--fresh-seed``, ``ggcnn``). The baselines (``highest``, ``highest+clearance``;
``highest`` on the fresh rounds) run once into ``WORK/baselines``: the bins are fixed by (seed, mode, round), so every
network meets the same ones. A finished step (its ``results.json`` or ``real.json`` in ``WORK``) is reused, so the
script resumes after an interruption.

Printed per run: real-depth top-1 on the object, and each network planner minus its like-for-like baseline,
scene by scene (paired bootstrap over rounds, picking/figures.py), success points with their 95 % interval.
"Ahead" is a difference above 0; "clear" one whose interval lies above 0. The precision is the training's
arithmetic; the picking planners run every network in fp32 (channels-last). ``--record`` writes RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # a checkout without the editable install
sys.path.insert(0, str(Path(__file__).resolve().parent))

ROOT = Path(__file__).resolve().parents[1]
MODES = ("pile", "packed")
DEFAULT_REAL = ROOT.parent / "shared" / "realdepth" / "primesense_single_object"


def run_step(argv: list, log: Path) -> None:
    """Run one step's command (an argument list, no shell) with its output in ``log``; exit naming it on failure."""
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, "w") as out:
        proc = subprocess.run([str(a) for a in argv], stdout=out, stderr=subprocess.STDOUT, cwd=ROOT.parent, check=False)
    if proc.returncode != 0:
        raise SystemExit(f"error: {' '.join(map(str, argv[:4]))} ... failed (exit {proc.returncode}); its output: {log}")


def picking(out: Path, planners: list, rounds: int, seed: int, args, checkpoint: Path | None = None) -> dict:
    """``{(planner, mode): RoundResult list}`` of one picking-benchmark run (reused where ``out/results.json`` exists)."""
    from bingrasp.picking.report import read_rounds

    if not (out / "results.json").is_file():
        argv = [sys.executable, "-m", "bingrasp.picking", "bench", "--dataset", args.dataset, "--rounds", rounds, "--objects"]
        argv += [args.objects, "--planners", *planners, "--seed", seed, "--workers", args.workers, "--out", out]
        run_step(argv + (["--checkpoint", checkpoint] if checkpoint else []), out.with_suffix(".log"))
    meta, results = read_rounds(out / "results.json")
    if meta["seed"] != seed or meta["rounds"] != rounds:
        raise SystemExit(f"error: {out} holds seed {meta['seed']}, {meta['rounds']} rounds, not {seed}, {rounds}; move it away")
    return results


def training_finished(model: Path) -> bool:
    """Did the training in ``model`` run to its end? (model.json is written at every better epoch, so a training
    still running or cut short has one too; its last checkpoint says whether it finished.)"""
    from bingrasp.model.checkpoint import LAST, load_state

    return (model / LAST).is_file() and bool(load_state(model / LAST).get("finished", False))


def train(folder: Path, seed: int, precision: str, args) -> float | None:
    """Train one network into ``folder/model``, or finish one cut short there; its training seconds (None: reused)."""
    if training_finished(folder / "model"):
        return None
    t = time.perf_counter()
    argv = [sys.executable, "-m", "bingrasp.model", "train", args.dataset, "--out", folder / "model", "--preset", args.preset]
    config = ["--config", args.train_config] if args.train_config else []  # a [train] TOML over the preset
    run_step(argv + config + ["--seed", seed, "--precision", precision], folder / "train.log")
    return time.perf_counter() - t


def real_depth(folder: Path, args) -> dict | None:
    """bench_realdepth.py's counts for the network in ``folder`` (None without a real-depth folder)."""
    if args.real_depth is None or not Path(args.real_depth).is_dir():
        return None
    if not (folder / "real.json").is_file():
        argv = [sys.executable, ROOT / "benchmarks" / "bench_realdepth.py", "--images", args.real_depth, "--model", folder / "model"]
        run_step(argv + ["--json", folder / "real.json", "--sheet", folder / "real.png"], folder / "real.log")
    return json.loads((folder / "real.json").read_text())


def difference_cell(network: list, baseline: list) -> tuple[str, bool, bool]:
    """'+d (lo to hi)' success points of network minus baseline over the same rounds, ahead?, clear?"""
    import numpy as np

    from bingrasp.picking.figures import difference_text, paired_difference

    d = paired_difference(network, baseline, np.random.default_rng(0))["success"]
    return difference_text(d), d.value > 0, d.low > 0


def run_lines(name: str, real: dict | None, demo: dict, fresh: dict, base_demo: dict, base_fresh: dict) -> tuple[list, int, int]:
    """The printed lines of one network and the count of its comparisons it is ahead in, of all."""
    lines, ahead, total = [], 0, 0
    if real is not None:
        lines.append(f"{name}: real depth top-1 on the object {real['top1']['object']} of {real['images']}")
    else:
        lines.append(f"{name}: (no real-depth images)")
    comparisons = [
        ("demo scenes, alone", demo, "ggcnn", base_demo, "highest"),
        ("demo scenes, +clearance", demo, "ggcnn+clearance", base_demo, "highest+clearance"),
        ("fresh rounds, alone", fresh, "ggcnn", base_fresh, "highest"),
    ]
    for label, runs, planner, base, baseline in comparisons:
        cells = []
        for mode in MODES:
            cell, is_ahead, is_clear = difference_cell(runs[(planner, mode)], base[(baseline, mode)])
            ahead, total = ahead + is_ahead, total + 1
            cells.append(f"{mode} {cell}{' clear' if is_clear else ''}")
        lines.append(f"  {label}: {planner} - {baseline} success points: " + "; ".join(cells))
    return lines, ahead, total


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", type=Path, required=True, help="the demo's dataset (outputs/demo/dataset)")
    ap.add_argument("--work", type=Path, default=Path("runs/seeds"), help="folder of the trainings and benchmark runs")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="training seeds")
    ap.add_argument("--precisions", nargs="+", default=["fp32", "bf16"], choices=["fp32", "bf16"], help="training arithmetic")
    ap.add_argument("--preset", default="quick", help="training preset (the demo's: quick)")
    ap.add_argument("--train-config", type=Path, help="a TOML file whose [train] table changes the preset (model train --config)")
    ap.add_argument("--rounds", type=int, default=12, help="rounds per mode on the demo's scene bins (seed 0; the demo's 12)")
    ap.add_argument("--fresh-rounds", type=int, default=60, help="fresh rounds per mode (0: none)")
    ap.add_argument("--fresh-seed", type=int, default=100)
    ap.add_argument("--objects", type=int, default=5, help="objects per round (the demo's 5)")
    ap.add_argument("--workers", type=int, default=2, help="worker processes of the picking benchmark")
    ap.add_argument("--real-depth", type=Path, default=DEFAULT_REAL if DEFAULT_REAL.is_dir() else None, help="real depth images")
    ap.add_argument("--record", action="store_true", help="write the figures into benchmarks/RESULTS.md")
    ap.add_argument("--title", default="the demo's network against the heuristics", help="what the RESULTS.md section is about")
    args = ap.parse_args(argv)
    if not (args.dataset / "dataset.json").is_file():
        ap.error(f"--dataset {args.dataset}: not a bingrasp dataset (no dataset.json); run the demo or headless/generate.py first")
    if args.rounds < 1 or args.fresh_rounds < 1:
        ap.error("--rounds and --fresh-rounds must be at least 1")
    if args.train_config is not None and not args.train_config.is_file():
        ap.error(f"--train-config {args.train_config}: no such file; give a TOML file with a [train] table")
    # the steps run in the checkout's parent folder: every path they get is absolute
    args.dataset, args.work = args.dataset.resolve(), args.work.resolve()
    args.train_config = args.train_config.resolve() if args.train_config else None

    base = args.work / "baselines"
    base_demo = picking(base / "demo_scenes", ["highest", "highest+clearance"], args.rounds, 0, args)
    base_fresh = picking(base / "fresh", ["highest"], args.fresh_rounds, args.fresh_seed, args)
    lines = [
        f"dataset {args.dataset}, preset {args.preset}{f' with {args.train_config.name}' if args.train_config else ''}; demo scene bins: {args.rounds} rounds, seed 0; fresh: {args.fresh_rounds} rounds, seed {args.fresh_seed}"
    ]
    ahead = total = 0
    for precision in args.precisions:
        for seed in args.seeds:
            name = f"{precision}_s{seed}"
            folder = args.work / name
            seconds = train(folder, seed, precision, args)
            model = folder / "model"
            real = real_depth(folder, args)
            demo = picking(folder / "demo_scenes", ["ggcnn", "ggcnn+clearance"], args.rounds, 0, args, model)
            fresh = picking(folder / "fresh", ["ggcnn"], args.fresh_rounds, args.fresh_seed, args, model)
            got, a, n = run_lines(name, real, demo, fresh, base_demo, base_fresh)
            if seconds is not None:
                got[0] += f" (trained in {seconds:.0f} s)"
            ahead, total = ahead + a, total + n
            print("\n".join(got), flush=True)
            lines += got
    summary = f"network planner ahead of its baseline in {ahead} of {total} comparisons"
    print(summary)
    lines.append(summary)
    if args.record:
        from results_md import record

        record(f"seeds and precisions: {args.title}", lines)
    return 0


if __name__ == "__main__":
    sys.exit(main())
