"""Ray benchmark (farm/): grasp trials/s through Ray on 1 and 2 workers, Ray's overhead per task, scenes/min.

    python benchmarks/bench_farm.py [--objects cube sphere ...] [--scenes 8] [--skip-scenes] [--no-record]

Prints, and writes as its section of benchmarks/RESULTS.md:
* trials/s of ``python -m bingrasp.sim run --workers 1`` (the plain command) and of
  ``python -m bingrasp.farm run sim`` on a local Ray with 1 and with 2 CPUs, and the
  ratio of 2 workers to 1 (target: at least 1.8x);
* Ray's overhead against the plain command at the default task size (24 candidates a
  task): the 1-worker Ray run's time over the plain command's, as a percentage and per
  task (target: under 5 %); both times are the runs' own clocks, without interpreter
  start-up and, for Ray, without starting the cluster (printed apart);
* scenes/min through Ray (2 CPUs, ranges of ``--scenes / 2`` scenes) against the same
  scenes as two ``generate.py --shard i/2`` processes started by hand, side by side.
Every Ray run is in a loopback-only network namespace (``--isolate-network``). Every command
runs in a session of its own, as Ray's processes do: with the kernel's autogroup scheduling
(``/proc/sys/kernel/sched_autogroup_enabled``) a busy machine gives each session an equal
share, so a plain command in the benchmark's session would be handicapped against Ray.
Timings on a shared 2-core machine drift by up to 25 %: compare ratios within one run.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))

from results_md import record  # noqa: E402

OBJECTS = ["cube", "sphere", "cylinder", "box", "pyramid", "ring"]
SIM_SETTINGS = ["--preset", "quick", "--seed", "0"]
SCENE_SETTINGS = ["--seed", "0", "--preset", "quick"]


def _run(argv: list[str], timeout_s: float = 1800) -> tuple[str, float]:
    started = time.perf_counter()
    proc = subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=timeout_s, check=False, start_new_session=True)
    if proc.returncode != 0:
        raise SystemExit(f"failed ({proc.returncode}): {' '.join(argv)}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return proc.stdout, time.perf_counter() - started


def _trials(library: Path) -> int:
    return sum(json.loads(p.read_text())["summary"]["num_trials"] for p in (library / "objects").glob("*.json"))


def _outcomes(library: Path) -> dict:
    """{(object, grasp id): [trial successes]} of a library."""
    out = {}
    for path in (library / "objects").glob("*.json"):
        for g in json.loads(path.read_text())["grasps"]:
            out[(path.stem, g["grasp_id"])] = [t["success"] for t in g["trials"]]
    return out


def _agreement(plain: Path, ray: Path) -> str:
    """How many candidates' trial outcomes differ between the two libraries (0: the same library)."""
    a, b = _outcomes(plain), _outcomes(ray)
    differ = sorted(k for k in a if a[k] != b.get(k))
    trials = sum(len(v) for v in a.values())
    if not differ and a.keys() == b.keys():
        return "the same trials and outcomes as the plain command"
    return (
        f"DIFFERS from the plain command: {len(differ)} of {len(a)} candidates ({trials} trials) have other outcomes, "
        f"e.g. {', '.join('/'.join(k) for k in differ[:3])}"
    )


def bench_sim(work: Path, objects: list[str]) -> list[str]:
    sources = [f"builtin:{name}" for name in objects]
    stdout, wall = _run(
        [
            sys.executable,
            "-m",
            "bingrasp.sim",
            "run",
            *sources,
            "--out",
            str(work / "plain"),
            "--workers",
            "1",
            *SIM_SETTINGS,
            "--progress-json",
        ]
    )
    plain_s = json.loads(stdout.strip().splitlines()[-1])["seconds"]  # the run's own clock, after the imports
    trials = _trials(work / "plain")
    rows, agreement = {}, {}
    for cpus in (1, 2):
        summary = work / f"ray{cpus}.json"
        _, ray_wall = _run(
            [
                sys.executable,
                "-m",
                "bingrasp.farm",
                "run",
                "sim",
                *sources,
                "--out",
                str(work / f"ray{cpus}"),
                *SIM_SETTINGS,
                "--num-cpus",
                str(cpus),
                "--isolate-network",
                "--no-progress",
                "--summary-json",
                str(summary),
            ]
        )
        doc = json.loads(summary.read_text())
        agreement[cpus] = _agreement(work / "plain", work / f"ray{cpus}")
        rows[cpus] = (doc["seconds"], doc["tasks"], ray_wall, doc["task_seconds"])
    (r1, tasks1, wall1, inside1), (r2, _, wall2, _) = rows[1], rows[2]
    overhead = (r1 - plain_s) / plain_s
    return [
        f"grasp simulation: {len(objects)} built-in objects ({', '.join(objects)}), {trials} trials, preset quick, seed 0",
        f"  plain command, --workers 1:   {plain_s:7.1f} s  {trials / plain_s:6.1f} trials/s  (process {wall:.1f} s)",
        f"  Ray, 1 worker:                {r1:7.1f} s  {trials / r1:6.1f} trials/s  ({tasks1} tasks; process {wall1:.1f} s with Ray's start)",
        f"  Ray, 2 workers:               {r2:7.1f} s  {trials / r2:6.1f} trials/s  (process {wall2:.1f} s)",
        f"  2 workers / 1 worker:         {r1 / r2:.2f}x  (target >= 1.8x)",
        f"  Ray overhead at the default task size (24 candidates): {100 * overhead:+.1f} % of the plain command, "
        f"{1000 * (r1 - plain_s) / tasks1:+.1f} ms per task (target < 5 %)",
        f"  Ray, 1 worker: the tasks computed {inside1:.1f} s of its {r1:.1f} s; scheduling, transfer and the driver's "
        f"writes: {100 * (r1 - inside1) / r1:.1f} %, {1000 * (r1 - inside1) / tasks1:.1f} ms per task",
        f"  library through Ray, 1 worker: {agreement[1]}",
        f"  library through Ray, 2 workers: {agreement[2]}",
    ]


def bench_scenes(work: Path, scenes: int) -> list[str]:
    _run(
        [
            sys.executable,
            str(REPO / "headless" / "generate.py"),
            "--out",
            str(work / "libsrc"),
            "--scenes",
            "1",
            "--preset",
            "labels",
            "--no-progress",
        ]
    )
    library = ["--library", str(work / "libsrc" / "library")]
    started = time.perf_counter()
    shards = [
        subprocess.Popen(
            [
                sys.executable,
                str(REPO / "headless" / "generate.py"),
                "--out",
                str(work / "shards"),
                "--scenes",
                str(scenes),
                "--shard",
                f"{i}/2",
                *library,
                *SCENE_SETTINGS,
                "--no-progress",
            ],
            cwd=REPO,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        for i in range(2)
    ]
    codes = [p.wait(timeout=1800) for p in shards]
    if any(codes):
        raise SystemExit(f"a --shard process failed: {codes}")
    shard_s = time.perf_counter() - started
    summary = work / "scenes.json"
    _, wall = _run(
        [
            sys.executable,
            "-m",
            "bingrasp.farm",
            "run",
            "scenes",
            "--out",
            str(work / "ray_scenes"),
            "--scenes",
            str(scenes),
            "--scenes-per-task",
            str(max(1, scenes // 2)),
            "--num-cpus",
            "2",
            "--isolate-network",
            "--no-progress",
            "--summary-json",
            str(summary),
            "--",
            *library,
            *SCENE_SETTINGS,
        ]
    )
    ray_s = json.loads(summary.read_text())["seconds"]
    return [
        f"scenes: {scenes} scenes, render preset quick (Cycles), seed 0",
        f"  --shard 0/2 and 1/2 by hand, side by side: {shard_s:6.1f} s  {60 * scenes / shard_s:5.1f} scenes/min",
        f"  Ray, 2 workers, {max(1, scenes // 2)} scenes a task:         {ray_s:6.1f} s  {60 * scenes / ray_s:5.1f} scenes/min "
        f"(with the closing pass; process {wall:.1f} s with Ray's start)",
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--objects", nargs="+", default=OBJECTS, help="built-in objects to simulate")
    parser.add_argument("--scenes", type=int, default=8, help="scenes for the scenes/min figures (default 8)")
    parser.add_argument("--skip-scenes", action="store_true")
    parser.add_argument("--no-record", action="store_true", help="print only; leave benchmarks/RESULTS.md alone")
    args = parser.parse_args(argv)
    if args.scenes < 2:
        parser.error(f"--scenes {args.scenes}: need at least 2 (two shards)")
    load = os.getloadavg()
    lines = [
        f"load average at the start: {load[0]:.1f} {load[1]:.1f} {load[2]:.1f} on {os.cpu_count()} cores "
        "(other work on the machine takes CPU from the workers: compare ratios only on a quiet machine)"
    ]
    print(lines[0], flush=True)
    with tempfile.TemporaryDirectory(prefix="bench_farm_") as tmp:
        for line in bench_sim(Path(tmp), args.objects):
            print(line, flush=True)
            lines.append(line)
        if not args.skip_scenes:
            for line in bench_scenes(Path(tmp), args.scenes):
                print(line, flush=True)
                lines.append(line)
    load = os.getloadavg()
    lines.append(f"load average at the end: {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}")
    print(lines[-1], flush=True)
    if not args.no_record:
        print(f"written to {record('farm: Ray (bench_farm.py)', lines)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
