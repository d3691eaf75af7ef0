"""Grasp simulation benchmark: trials per second per core, 2-worker scaling, fidelity, whole-object time.

    python benchmarks/bench_sim.py [--trials 600] [--agreement 500] [--skip-ring] [--frontier]

Prints, for the built-in cube and pybullet_data's random_urdfs/000:
* trials/s on one core with the default (fast) physics settings, on the object's real
  candidates with randomised parameters;
* the ratio of 2 worker processes to 1 (same total work);
* agreement of the fast settings with a high-fidelity reference (240 Hz, 50 solver
  iterations run to PyBullet's default residual) on the same trials (same candidates and parameters);
* the reference's own noise floor: its agreement with itself when every pose error moves by
  0.1 mm (the Panda's repeatability), with three times its solver iterations, and at 480 Hz
  throughout (no setting can agree with the reference better than it agrees with those);
* the whole-object time (skeleton, candidates, 10 trials each) of the ring on 2 workers;
* with ``--frontier``: trials/s and agreement of other physics rates on the same trials
  (60 Hz throughout, the rate a plain PyBullet probe reaches 250 trials/s with; a 60 Hz
  shake; 120 Hz throughout; a 120 Hz closing), so the trade between speed and fidelity is
  printed beside the default's.
Timings on a shared 2-core machine are pessimistic; compare ratios within one run.
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository's parent, so `bingrasp` imports from source

from bingrasp.sim.candidates import generate_candidates  # noqa: E402
from bingrasp.sim.config import build_config  # noqa: E402
from bingrasp.sim.decompose import convex_parts  # noqa: E402
from bingrasp.sim.gripper import write_urdf  # noqa: E402
from bingrasp.sim.parameters import derive_intervals, sample_params  # noqa: E402
from bingrasp.sim.pipeline import ObjectJob, load_job_mesh, mass_properties, run  # noqa: E402
from bingrasp.sim.progress import Progress  # noqa: E402
from bingrasp.sim.skeleton import skeletonize  # noqa: E402
from bingrasp.sim.stats import wilson_interval  # noqa: E402
from bingrasp.sim.world import GraspWorld, ObjectBody  # noqa: E402

REFERENCE_RESIDUAL = 1e-7  # PyBullet's default: all 50 iterations, every step
NUDGE = np.array([1e-4, 0.0, 0.0, 0.0, 0.0, 0.0])  # m and rad, added to each trial's pose error


def setup(name: str, cfg, work: Path):
    """Body, candidates and parameter intervals of a built-in object."""
    obj = load_job_mesh(ObjectJob(name, f"builtin:{name}"), cfg)
    parts = convex_parts(obj.mesh, cfg.objects, work / "cache")
    T_com, inertia, radius = mass_properties(obj)
    body = ObjectBody(name, tuple(str(p) for p in parts), T_com, inertia, radius)
    skel = skeletonize(obj.mesh, cfg.skeleton, cfg.gripper.finger_width_m, np.random.default_rng(0))
    cands, _ = generate_candidates(obj.mesh, skel.centres, cfg.gripper, cfg.candidates, np.random.default_rng(0))
    intervals = derive_intervals(obj.volume_m3(), cfg.gripper, cfg.trials)
    return body, [(c.T_obj_grasp, c.open_width_m, c.width_m) for c in cands], intervals


def make_trials(cands, intervals, n, seed=0):
    rng = np.random.default_rng(seed)
    params = sample_params(intervals, rng, n)
    return [(cands[i % len(cands)], params[i]) for i in range(n)]


def run_trials(args):
    """Worker: run trials in a fresh world; returns (outcomes, seconds of stepping)."""
    body, trials, gripper, physics, urdf = args
    world = GraspWorld(gripper, physics, urdf)
    world.load_object(body)
    world.run_trial(trials[0][0][0], trials[0][0][1], trials[0][0][2], trials[0][1])  # warm-up
    t0 = time.perf_counter()
    out = [world.run_trial(c[0], c[1], c[2], p).success for c, p in trials]
    dt = time.perf_counter() - t0
    world.close()
    return out, dt


FRONTIER = {
    "60 Hz throughout": {"close_hz": 60.0, "shake_rate_hz": 60.0},
    "shake at 60 Hz": {"shake_rate_hz": 60.0},
    "closing at 120 Hz": {"close_hz": 120.0},
    "120 Hz throughout": {"hz": 120.0, "close_hz": 120.0, "shake_rate_hz": 120.0},
}
"""Other physics rates than the default's, compared on the same trials (``--frontier``)."""


def bench_frontier(name, body, trials, ref, cfg, urdf):
    """Trials/s on one core and agreement with the reference outcomes ``ref`` of each FRONTIER setting."""
    for label, change in FRONTIER.items():
        physics = dataclasses.replace(cfg.physics, **change)
        out, dt = run_trials((body, trials, cfg.gripper, physics, urdf))
        same = np.array(out) == np.array(ref)
        lo, hi = wilson_interval(int(same.sum()), len(same))
        print(
            f"{'':11s} {label:18s} {len(trials) / dt:6.0f} trials/s/core, agreement {same.mean():.1%} [{lo:.1%}-{hi:.1%}], held {np.mean(out):.0%}"
        )


def bench_object(name, cfg, work, urdf, n_trials, n_agree, frontier=False):
    body, cands, intervals = setup(name, cfg, work)
    trials = make_trials(cands, intervals, n_trials)
    outcomes, dt = run_trials((body, trials, cfg.gripper, cfg.physics, urdf))
    rate1 = n_trials / dt
    # 2 workers, same total work, dealt alternately so both get the same mix of candidates
    # (contiguous halves differ in how many trials end early); time the parallel section only
    half = n_trials // 2
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(2) as pool:
        pool.map(run_trials, [(body, trials[:2], cfg.gripper, cfg.physics, urdf)] * 2)  # start and import
        t0 = time.perf_counter()
        pool.map(
            run_trials,
            [
                (body, trials[0 : 2 * half : 2], cfg.gripper, cfg.physics, urdf),
                (body, trials[1 : 2 * half : 2], cfg.gripper, cfg.physics, urdf),
            ],
        )
        wall2 = time.perf_counter() - t0
    rate2 = 2 * half / wall2
    ref_physics = dataclasses.replace(cfg.physics, hz=240.0, solver_iterations=50, solver_residual=REFERENCE_RESIDUAL)
    agree_trials = trials[:n_agree]
    fast, _ = run_trials((body, agree_trials, cfg.gripper, cfg.physics, urdf))
    ref, dt_ref = run_trials((body, agree_trials, cfg.gripper, ref_physics, urdf))
    same = np.array(fast) == np.array(ref)
    agreement = float(np.mean(same))
    lo, hi = wilson_interval(int(same.sum()), len(same))
    # the noise floor: the reference against itself with every pose error moved by 0.1 mm
    # (the Panda's repeatability), a change no setting should be judged by
    nudged = [(c, dataclasses.replace(p, pose_error=tuple(np.add(p.pose_error, NUDGE)))) for c, p in agree_trials]
    ref_nudged, _ = run_trials((body, nudged, cfg.gripper, ref_physics, urdf))
    floor = float(np.mean(np.array(ref) == np.array(ref_nudged)))
    # the reference's own convergence: the same trials with three times the solver iterations
    finer, _ = run_trials(
        (body, agree_trials, cfg.gripper, dataclasses.replace(ref_physics, solver_iterations=3 * ref_physics.solver_iterations), urdf)
    )
    converged = float(np.mean(np.array(ref) == np.array(finer)))
    # and with half its time step: the reference's own convergence in time
    halved = dataclasses.replace(ref_physics, hz=2 * ref_physics.hz, close_hz=2 * ref_physics.hz, shake_rate_hz=2 * ref_physics.hz)
    finer_dt, _ = run_trials((body, agree_trials, cfg.gripper, halved, urdf))
    converged_dt = float(np.mean(np.array(ref) == np.array(finer_dt)))
    print(
        f"{name:11s} candidates {len(cands):4d}  1 worker {rate1:6.0f} trials/s/core  2 workers {rate2:6.0f} trials/s "
        f"(x{rate2 / rate1:.2f})  success {np.mean(outcomes):.0%}"
    )
    print(
        f"{'':11s} agreement {cfg.physics.hz:.0f} Hz (shake {cfg.physics.shake_rate_hz:.0f} Hz)/{cfg.physics.solver_iterations} it/residual {cfg.physics.solver_residual:g} "
        f"vs 240 Hz/50 it/residual {REFERENCE_RESIDUAL:g}: {agreement:.1%} "
        f"[95 % interval {lo:.1%}-{hi:.1%}] of {len(agree_trials)} trials (fast held {np.mean(fast):.0%}, reference {np.mean(ref):.0%}; reference {len(agree_trials) / dt_ref:.0f} trials/s)"
    )
    print(
        f"{'':11s} noise floor: the reference agrees with itself on {floor:.1%} when every pose error moves by 0.1 mm, "
        f"on {converged:.1%} with {3 * ref_physics.solver_iterations} solver iterations instead of {ref_physics.solver_iterations}, "
        f"and on {converged_dt:.1%} at {halved.hz:.0f} Hz throughout (held {np.mean(finer_dt):.0%})"
    )
    if frontier:
        bench_frontier(name, body, agree_trials, ref, cfg, urdf)
    return rate1, rate2 / rate1, agreement


def bench_ring(cfg, work):
    cfg10 = dataclasses.replace(cfg, trials=dataclasses.replace(cfg.trials, min_trials=10, max_trials=10))
    t0 = time.perf_counter()
    import io

    run(
        [ObjectJob("ring", "builtin:ring")],
        cfg10,
        work / "ring_lib",
        workers=2,
        seed=0,
        cache_dir=work / "ring_cache",
        progress=Progress(1, json_lines=True, stream=io.StringIO()),
    )
    wall = time.perf_counter() - t0
    from bingrasp.common.library import GraspLibrary

    doc = GraspLibrary(work / "ring_lib").load_object("ring")
    n = len(doc["grasps"])
    t = doc["timings"]
    print(
        f"ring whole object on 2 workers: {wall:.1f} s ({n} candidates x 10 trials; decomposition {t['decomposition_s']:.1f} s, "
        f"skeleton {t['skeleton_s']:.2f} s, candidates {t['candidates_s']:.2f} s, worker start included)"
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=600)
    ap.add_argument("--agreement", type=int, default=500, help="trials compared with the reference (a few hundred: +-1.5 %%)")
    ap.add_argument("--preset", default="full")
    ap.add_argument("--skip-ring", action="store_true")
    ap.add_argument("--frontier", action="store_true", help="also time other physics rates and print their agreement")
    args = ap.parse_args(argv)
    cfg = build_config(args.preset)
    print(
        f"bingrasp sim benchmark: {os.cpu_count()} CPUs, physics {cfg.physics.hz:.0f} Hz (closing {cfg.physics.close_hz:.0f} Hz, "
        f"shake {cfg.physics.shake_rate_hz:.0f} Hz) / {cfg.physics.solver_iterations} iterations, "
        f"SAT contacts {cfg.physics.sat_contacts}"
    )
    with tempfile.TemporaryDirectory(prefix="bench_sim_") as tmp:
        work = Path(tmp)
        urdf = str(write_urdf(cfg.gripper, work))
        for name in ("cube", "random_000"):
            bench_object(name, cfg, work, urdf, args.trials, args.agreement, args.frontier)
        if not args.skip_ring:
            bench_ring(cfg, work)


if __name__ == "__main__":
    main()
