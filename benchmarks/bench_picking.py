"""Closed-loop picking: cost of each piece and of a round, per planner; prints its figures.

    .venv/bin/python benchmarks/bench_picking.py                          # baselines only
    .venv/bin/python benchmarks/bench_picking.py --checkpoint outputs/demo/model

Figures: ms per planner call on the benchmark's 640x480 depth (plain and with the
hand clearance check, the ratio beside), ms per executed grasp in PyBullet, depth
rendering ms, and seconds per round of 5 objects for each planner. A busy 2-core
machine gives pessimistic timings: compare the ratios within one run.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # a checkout without the editable install

from bingrasp.common.seeding import derive_rng  # noqa: E402
from bingrasp.picking.cli import build_planners  # noqa: E402
from bingrasp.sim.picking.bench import run_round  # noqa: E402
from bingrasp.sim.picking.objects import sample_objects  # noqa: E402
from bingrasp.sim.picking.world import PickingConfig, PickingWorld  # noqa: E402


def _median_ms(fn, reps: int) -> float:
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1000 * statistics.median(times)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", help="GG-CNN model folder (adds the ggcnn planners)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds per planner for the per-round time")
    parser.add_argument("--reps", type=int, default=10)
    args = parser.parse_args(argv)
    names = ["random", "random+clearance", "highest", "highest+clearance"] + (["ggcnn", "ggcnn+clearance"] if args.checkpoint else [])
    planners = build_planners(names, args.checkpoint, 0.015)
    cfg = PickingConfig(fx=457.0, fy=457.0)
    with tempfile.TemporaryDirectory() as tmp:
        world = PickingWorld(cfg, tmp)
        try:
            rng = derive_rng(0, "picking", "pile", 0)
            world.fill(sample_objects(5, rng), "pile", rng)
            render_ms = _median_ms(world.render_depth, args.reps)
            depth = world.render_depth()
            ws = world.workspace_mask(depth)
            print(f"depth rendering (640x480, tiny renderer): {render_ms:.1f} ms")
            call_ms = {}
            for name, planner in planners.items():
                call_ms[name] = _median_ms(lambda: planner(depth, cfg.K, np.random.default_rng(0), ws), args.reps)
            for name, ms in call_ms.items():
                base = call_ms.get(name.split("+")[0])
                ratio = f"  ({ms / base:.2f}x the plain planner)" if "+" in name and base else ""
                print(f"planner call {name:<18} {ms:8.1f} ms{ratio}")
            T_cam_grasp, width = planners["highest"](depth, cfg.K, np.random.default_rng(0), ws)[0]
            T = cfg.T_world_cam @ T_cam_grasp
            grasp_ms = []
            for _ in range(max(3, args.reps // 2)):  # the same scene each time (a pick removes its object)
                rng = derive_rng(0, "picking", "pile", 0)
                world.fill(sample_objects(5, rng), "pile", rng)
                grasp_ms.append(_median_ms(lambda: world.grasp(T, width), 1))
            print(f"executed grasp (approach, close, lift, settle): {statistics.median(grasp_ms):.0f} ms")
            for name, planner in planners.items():
                t = time.perf_counter()
                attempts = 0
                for i in range(args.rounds):
                    attempts += len(run_round(world, planner, "pile", i, 0, 5).attempts)
                s = (time.perf_counter() - t) / args.rounds
                print(f"round of 5 objects {name:<18} {s:6.2f} s ({attempts / args.rounds:.1f} attempts)")
        finally:
            world.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
