"""``python -m bingrasp.farm``: the grasp simulation and scene ranges on Ray, and one range for job templates.

    python -m bingrasp.farm run sim [MESHES] --out LIB [--seed S] [--preset quick|full] [--set K=V] [--address local|auto|HOST:PORT]
    python -m bingrasp.farm run scenes --library LIB --out DS --scenes N [--start S] [--seed X] [--scenes-per-task K]
                                       [--recycle-after M] [--gpus-per-task G] [--address ...] [-- MORE generate.py OPTIONS]
    python -m bingrasp.farm chunk --range A-B [--recycle-after M] [--blender EXE] -- --library LIB --out DS --seed X ...

``run`` prints progress over all tasks, retries tasks whose worker died, and a rerun
does only what is missing. ``chunk`` renders one range in fresh processes without
Ray: the command of the Open Job Description and Flamenco templates and SLURM arrays.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from ..sim.cli import add_job_arguments
from .errors import FarmError
from .ranges import parse_range

RESERVED_GENERATE_OPTIONS = ("--out", "--start", "--scenes", "--shard")


def _cluster_args(p: argparse.ArgumentParser, gpus: bool) -> None:
    g = p.add_argument_group("cluster")
    g.add_argument(
        "--address",
        default="local",
        help="local (default: a Ray started for this run), auto (the cluster this "
        "machine belongs to: ray start, Ray Jobs, KubeRay) or HOST:PORT / ray://HOST:PORT",
    )
    g.add_argument("--num-cpus", type=int, default=None, help="local only: logical CPUs of the local Ray (default: all cores)")
    if gpus:
        g.add_argument("--num-gpus", type=int, default=None, help="local only: logical GPUs of the local Ray (default: detected)")
    g.add_argument("--retries", type=int, default=3, help="times Ray reruns a task whose worker died or was killed (default 3)")
    g.add_argument(
        "--isolate-network",
        action="store_true",
        help="Linux: run in a network namespace with only the loopback "
        "interface, so a local Ray cannot be reached from outside (unshare --user --net)",
    )
    g.add_argument("--no-progress", action="store_true", help="plain lines instead of a progress bar")
    g.add_argument("--summary-json", type=Path, default=None, help="write the run's summary (tasks, seconds, devices) here")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m bingrasp.farm", description="bingrasp past one machine: Ray tasks and job templates.")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a job on Ray").add_subparsers(dest="job", required=True)

    sim = run.add_parser("sim", help="grasp simulation: an object's preparation and batches of its candidates as tasks")
    add_job_arguments(sim, "library folder (on a cluster: storage every node sees at this path)")
    sim.add_argument(
        "--candidates-per-task",
        type=int,
        default=None,
        help="candidates of one object per trials task (default 24; rounded down to a multiple of 6)",
    )
    _cluster_args(sim, gpus=False)

    sc = run.add_parser("scenes", help="scene generation: ranges of scene indices as tasks, each in fresh bpy processes")
    sc.add_argument("--out", required=True, help="dataset folder (on a cluster: storage every node sees at this path)")
    sc.add_argument("--scenes", type=int, required=True, help="scenes in the dataset")
    sc.add_argument("--start", type=int, default=0, help="index of the first scene (default 0)")
    sc.add_argument("--scenes-per-task", type=int, default=8, help="scenes in one task's range (default 8)")
    sc.add_argument("--recycle-after", type=int, default=None, help="a fresh process after this many scenes (default: one per task)")
    sc.add_argument("--gpus-per-task", type=float, default=0, help="GPUs a task asks Ray for; the render uses those (default 0: CPU)")
    sc.add_argument(
        "--blender",
        default=None,
        help="a Blender executable: run blender -b -P headless/generate.py (default: this Python with the bpy module)",
    )
    sc.add_argument("--task-timeout", type=float, default=None, help="seconds one process may run before it is killed and retried")
    _cluster_args(sc, gpus=True)

    ch = sub.add_parser("chunk", help="render one range of scenes in fresh processes (job templates, SLURM arrays)")
    ch.add_argument("--range", required=True, help="FIRST-LAST (both included) or one index, e.g. {{Task.Param.Scenes}}")
    ch.add_argument("--out", required=True, help="dataset folder")
    ch.add_argument("--recycle-after", type=int, default=None, help="a fresh process after this many scenes (default: one)")
    ch.add_argument("--blender", default=None, help="a Blender executable (default: this Python with bpy)")
    ch.add_argument("--python", default=sys.executable, help=argparse.SUPPRESS)
    return parser


def _split_generate_args(argv: list[str]) -> tuple[list[str], list[str]]:
    """Farm options before ``--``, generate.py options after it."""
    if "--" in argv:
        i = argv.index("--")
        return argv[:i], argv[i + 1 :]
    return argv, []


def _check_generate_args(extra: list[str]) -> None:
    for item in extra:
        if item.split("=")[0] in RESERVED_GENERATE_OPTIONS:
            raise FarmError(
                f"{item} after --: the farm sets --out, --start and --scenes of each range itself; give --out, "
                "--start and --scenes before --, and no --shard (the tasks are the shards)"
            )


def _generate_value(extra: list[str], option: str) -> str | None:
    for i, item in enumerate(extra):
        if item == option and i + 1 < len(extra):
            return extra[i + 1]
        if item.startswith(option + "="):
            return item.split("=", 1)[1]
    return None


def _run_sim(args) -> int:
    from ..common.config_layers import set_tables
    from ..sim.cli import report_library_state, source_sha256
    from ..sim.config import UNITS, ConfigError, build_config, preset_objects
    from ..sim.library_writer import id_clashes
    from ..sim.pipeline import make_jobs
    from .cluster import ClusterOptions, cluster_summary, connect
    from .progress import TaskProgress
    from .sim_tasks import DEFAULT_CANDIDATES_PER_TASK, run_sim, write_sim_config

    per_task = DEFAULT_CANDIDATES_PER_TASK if args.candidates_per_task is None else args.candidates_per_task
    if per_task < 1:
        raise FarmError(f"--candidates-per-task {per_task}: must be at least 1")
    if args.seed < 0:
        raise FarmError(f"--seed {args.seed}: must be >= 0")
    if args.unit and args.unit not in UNITS:
        raise FarmError(f"--unit {args.unit}: use one of {', '.join(sorted(UNITS))}")
    try:
        overrides = set_tables(args.set)
        if args.unit:
            overrides.setdefault("objects", {})["unit"] = args.unit
        cfg = build_config(args.preset, args.config, overrides)
    except ConfigError as err:
        raise FarmError(str(err)) from None
    jobs = make_jobs(args.meshes, args.unit, preset_objects(args.preset))
    root = Path(args.out).expanduser().resolve()
    clashes = id_clashes(root, jobs, source_sha256)  # as the plain command: never overwrite another mesh's grasps
    if clashes:
        raise FarmError("; ".join(clashes))
    options = ClusterOptions(args.address, args.num_cpus)
    with connect(options) as ray:
        workers = int(ray.cluster_resources().get("CPU", 1))
        progress = TaskProgress("sim", plain=args.no_progress)
        progress.note(f"[farm] Ray: {cluster_summary(ray)}; {len(jobs)} object(s) -> {root}")
        root.mkdir(parents=True, exist_ok=True)
        write_sim_config(root, cfg, args.seed, workers)
        summary = run_sim(
            ray,
            jobs,
            cfg,
            root,
            seed=args.seed,
            cache_dir=args.cache,
            force=args.force,
            candidates_per_task=per_task,
            retries=args.retries,
            progress=progress,
        )
        progress.close()
    report_library_state(root, summary["done"], strict=None)  # unreadable object files kept out of the index, mesh repairs
    out = {
        "library": str(root),
        "written": summary["done"],
        "skipped": summary["skipped"],
        "failed": summary["failed"],
        "tasks": summary["tasks"],
        "seconds": round(summary["seconds"], 3),
        "task_seconds": round(summary["task_seconds"], 3),
        "workers": workers,
    }
    print(json.dumps(out, indent=1))
    if args.summary_json:
        args.summary_json.write_text(json.dumps(out, indent=1), encoding="utf-8")
    return 1 if summary["failed"] else 0


def _run_scenes(args, extra: list[str]) -> int:
    from .cluster import ClusterOptions, cluster_summary, connect
    from .progress import TaskProgress
    from .scene_tasks import SceneJob, run_scenes

    _check_generate_args(extra)
    if args.scenes < 1:
        raise FarmError(f"--scenes {args.scenes}: must be at least 1")
    if args.start < 0:
        raise FarmError(f"--start {args.start}: must be >= 0")
    recycle = args.recycle_after or args.scenes_per_task
    if recycle < 1:
        raise FarmError(f"--recycle-after {recycle}: must be at least 1")
    if _generate_value(extra, "--library") is None:
        raise FarmError("give the grasp library after --: -- --library LIB (the tasks must not each write a built-in one)")
    out = str(Path(args.out).expanduser().resolve())
    job = SceneJob(out, tuple(extra + ["--no-progress"]), blender=args.blender, recycle_after=recycle, timeout_s=args.task_timeout)
    with connect(ClusterOptions(args.address, args.num_cpus, args.num_gpus)) as ray:
        progress = TaskProgress("scenes", plain=args.no_progress)
        progress.note(f"[farm] Ray: {cluster_summary(ray)}; scenes {args.start}..{args.start + args.scenes - 1} -> {out}")
        summary = run_scenes(
            ray, job, args.start, args.start + args.scenes, args.scenes_per_task, args.gpus_per_task, args.retries, progress
        )
        progress.close()
    made = sum(1 for _ in summary["tasks"])
    print(f"{made} range(s) rendered, {summary['skipped_ranges']} already complete, in {summary['seconds']:.1f} s -> {out}")
    if args.summary_json:
        args.summary_json.write_text(json.dumps(summary, indent=1), encoding="utf-8")
    if summary["failed_scenes"] or summary["finish"]["failed_scenes"]:
        print(
            f"scene ranges with failed or rejected scenes: {', '.join(summary['failed_scenes'])}; rerun the same command to retry the "
            "failed ones (a scene the sampler rejected, named in the range's log, comes out the same: change the config it names)",
            file=sys.stderr,
        )
        return 1
    return 0


def _chunk(args, extra: list[str]) -> int:
    from .scene_tasks import SceneJob, render_range

    _check_generate_args(extra)
    first, end = parse_range(args.range)
    recycle = args.recycle_after or (end - first)
    if recycle < 1:
        raise FarmError(f"--recycle-after {recycle}: must be at least 1")
    job = SceneJob(
        str(Path(args.out).expanduser().resolve()),
        tuple(extra + ["--no-progress"]),
        blender=args.blender,
        python=args.python,
        recycle_after=recycle,
    )
    result = render_range(job, first, end)
    print(json.dumps(result))
    return 1 if result["failed_scenes"] else 0


def _isolated(argv: list[str]) -> int:
    """Run this same command again inside a loopback-only network namespace (netns.py)."""
    import subprocess

    from .netns import wrap
    from .subproc import child_env

    proc = subprocess.run(wrap([sys.executable, "-m", "bingrasp.farm", *argv]), env=child_env({"BINGRASP_FARM_ISOLATED": "1"}), check=False)
    if proc.returncode not in (0, 1, 2):
        print(
            f"note: --isolate-network: the namespace run ended with {proc.returncode}; where unprivileged user namespaces "
            "are off (sysctl kernel.unprivileged_userns_clone=0), leave the option out",
            file=sys.stderr,
        )
    return proc.returncode


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    own, extra = _split_generate_args(argv)
    args = build_parser().parse_args(own)
    try:
        if getattr(args, "isolate_network", False) and os.environ.get("BINGRASP_FARM_ISOLATED") != "1":
            return _isolated(argv)
        if args.command == "run" and args.job == "sim":
            if extra:
                raise FarmError(f"{' '.join(extra)}: run sim takes no options after --")
            return _run_sim(args)
        if args.command == "run":
            return _run_scenes(args, extra)
        return _chunk(args, extra)
    except FarmError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
