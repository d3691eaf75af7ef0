"""Scene generation on Ray: a task is a range of scene indices, rendered by fresh processes.

Each range runs ``headless/generate.py`` (bpy from PyPI, or ``blender -b -P`` with
``--blender``) as a subprocess with ``--start FIRST --scenes COUNT``, and a new process
every ``recycle_after`` scenes: bpy state is never shared between tasks, and memory
stays flat however long the run. Scene *i* draws from its own stream of the run
seed, and every scene folder is written atomically, so a range that runs twice (a
retry, a rerun) changes nothing. Ranges whose scenes are all complete are not
started again. The run ends with the plain command over the whole range, which
skips every complete scene and leaves ``dataset.json`` and ``index.sqlite`` as one
machine's run would (tasks write ``scene_count`` of their own range end).

A task that asks for GPUs (``gpus_per_task``) renders with Cycles on the devices Ray
assigned it: ``CUDA_VISIBLE_DEVICES`` is set to them for the subprocess and
``--set render.device=GPU`` is passed down.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..common.dataset_layout import scene_id
from .errors import FarmError, TaskKilled
from .progress import TaskProgress
from .ranges import format_range, split_range
from .subproc import child_env, run_command

GENERATE_SCRIPT = Path(__file__).resolve().parent.parent / "headless" / "generate.py"
ANNOTATION_NAME = "annotation.json"  # the file written last in a scene folder (scene/dataset_writer.py)


@dataclass(frozen=True)
class SceneJob:
    """What every range of the run shares: the generate.py options and how to start it."""

    out: str  # dataset folder
    generate_args: tuple[str, ...]  # generate.py options other than --out/--start/--scenes/--shard
    blender: str | None = None  # a Blender executable (blender -b -P generate.py --); None: this Python with bpy
    python: str = field(default_factory=lambda: sys.executable)
    recycle_after: int = 8  # scenes per process
    timeout_s: float | None = None  # per process

    def command(self, first: int, end: int) -> list[str]:
        """The argument list that renders scenes ``first <= i < end``."""
        if self.blender:
            head = [self.blender, "-b", "--python-exit-code", "1", "-P", str(GENERATE_SCRIPT), "--"]
        else:
            head = [self.python, str(GENERATE_SCRIPT)]
        return [*head, "--out", self.out, "--start", str(first), "--scenes", str(end - first), *self.generate_args]


def scene_complete(out: str | Path, index: int) -> bool:
    """A scene is complete once its annotation (written last, atomically) is in place."""
    return (Path(out) / "scenes" / scene_id(index) / ANNOTATION_NAME).is_file()


def missing_ranges(out: str | Path, first: int, end: int, size: int) -> list[tuple[int, int]]:
    """The ranges of ``size`` scenes of ``[first, end)`` that still lack a scene."""
    return [(a, b) for a, b in split_range(first, end, size) if not all(scene_complete(out, i) for i in range(a, b))]


def render_range(job: SceneJob, first: int, end: int, gpu_ids: list | None = None, gpu_config: bool | None = None) -> dict:
    """Render ``[first, end)`` in processes of at most ``job.recycle_after`` scenes.

    Returns {"range", "failed_scenes" (process exit code 1: scenes the generator
    rejected), "processes", "seconds", "gpu_ids", "env_devices"}. A config error
    (exit code 2) raises FarmError; a process ended by a signal raises TaskKilled.
    ``gpu_config`` (default: whether there are ``gpu_ids``) passes ``render.device=GPU``:
    the device is part of the dataset's config, so every process of a GPU run passes it.
    """
    started = time.perf_counter()
    extra_env = {}
    if gpu_ids:
        extra_env["CUDA_VISIBLE_DEVICES"] = ",".join(str(int(g)) for g in gpu_ids)
    gpu_args = ["--set", "render.device=GPU"] if (bool(gpu_ids) if gpu_config is None else gpu_config) else []
    env = child_env(extra_env)
    failed, processes = [], 0
    for a, b in split_range(first, end, job.recycle_after):
        argv = job.command(a, b) + gpu_args
        result = run_command(argv, env=env, timeout_s=job.timeout_s)
        processes += 1
        if result.returncode == 1:
            failed.append(format_range(a, b))
        elif result.returncode != 0:
            raise FarmError(
                f"scenes {format_range(a, b)}: {' '.join(argv[:3])} ... exited with {result.returncode}:\n{result.output_tail[-2000:]}"
            )
    return {
        "range": format_range(first, end),
        "failed_scenes": failed,
        "processes": processes,
        "seconds": round(time.perf_counter() - started, 3),
        "gpu_ids": [int(g) for g in gpu_ids or []],
        "env_devices": extra_env.get("CUDA_VISIBLE_DEVICES"),
    }


def render_range_remote(job: SceneJob, first: int, end: int, use_gpus: bool, gpu_config: bool = False) -> dict:
    """Ray task: ``render_range`` on the GPUs Ray assigned this task (if it asked for any)."""
    import ray

    gpu_ids = ray.get_gpu_ids() if use_gpus else None
    result = render_range(job, first, end, gpu_ids, gpu_config=use_gpus or gpu_config)
    result["pid"] = os.getpid()
    return result


def run_scenes(
    ray,
    job: SceneJob,
    first: int,
    end: int,
    scenes_per_task: int = 8,
    gpus_per_task: float = 0,
    retries: int = 3,
    progress: TaskProgress | None = None,
) -> dict:
    """Render ``[first, end)`` into ``job.out`` on the connected Ray; returns a summary.

    {"tasks": [result of each range], "skipped_ranges": n, "failed_scenes": [...], "finish": exit code, "seconds"}
    """
    if scenes_per_task < 1:
        raise FarmError(f"--scenes-per-task {scenes_per_task}: must be at least 1")
    if gpus_per_task < 0:
        raise FarmError(f"--gpus-per-task {gpus_per_task}: must be >= 0")
    started = time.perf_counter()
    progress = progress or TaskProgress("scenes", plain=True)
    todo = missing_ranges(job.out, first, end, scenes_per_task)
    skipped = len(split_range(first, end, scenes_per_task)) - len(todo)
    remote = ray.remote(num_cpus=1, num_gpus=gpus_per_task, max_retries=retries, retry_exceptions=[TaskKilled])(render_range_remote)
    pending = {remote.remote(job, a, b, gpus_per_task > 0): (a, b) for a, b in todo}
    progress.add(len(pending) + 1)
    results, errors = [], []
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1, timeout=1.0)
        for ref in ready:
            a, b = pending.pop(ref)
            try:
                results.append(ray.get(ref))
                progress.finished(f"scenes {format_range(a, b)}")
            except ray.exceptions.RayError as err:
                cause = getattr(err, "cause", None) or err
                errors.append(f"scenes {format_range(a, b)}: {type(cause).__name__}: {cause}")
                progress.note(errors[-1])
                progress.finished(f"scenes {format_range(a, b)} FAILED")
    if errors:
        raise FarmError("ranges failed after retries:\n" + "\n".join(errors) + "\nrerun the same command to finish them")
    # the plain command over the whole range: skips complete scenes, writes dataset.json and the index as one machine does
    closing = SceneJob(job.out, job.generate_args, job.blender, job.python, recycle_after=max(1, end - first), timeout_s=job.timeout_s)
    finish_remote = ray.remote(num_cpus=1, max_retries=retries, retry_exceptions=[TaskKilled])(render_range_remote)
    final = ray.get(finish_remote.remote(closing, first, end, False, gpus_per_task > 0))
    progress.finished("finish (index, dataset.json)")
    failed = sorted({r for res in results for r in res["failed_scenes"]} | set(final["failed_scenes"]))
    return {
        "tasks": sorted(results, key=lambda r: int(r["range"].split("-")[0])),
        "skipped_ranges": skipped,
        "failed_scenes": failed,
        "finish": final,
        "seconds": round(time.perf_counter() - started, 3),
    }
