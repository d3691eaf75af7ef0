"""The grasp simulation on Ray: one task prepares an object, tasks of candidate batches run its trials.

The work and the files are those of ``python -m bingrasp.sim run`` (sim/pipeline.py):
``prepare_job`` (mesh, convex parts, skeleton, candidates; or a skip when the object
file is complete) runs as a task per object, the candidates' ``TrialTask`` chunks
run as tasks of ``candidates_per_task`` candidates, and the driver writes each object
with ``finish`` once its last batch is back, then the index. Every candidate draws
its trials from its own stream (seed, object id, grasp id), so the library is the
one a single process writes with the same seed, whatever the batching, the order
or the retries. Each task is retried by Ray when its worker dies (``max_retries``);
an exception inside the physics fails that object like in the plain command.

On a cluster the library folder (with its ``cache/``) must be on storage every node
sees at the same path.
"""

from __future__ import annotations

import time
from pathlib import Path

from ..common.atomic import write_json_atomic
from ..sim.gripper import write_urdf
from ..sim.library_writer import write_index
from ..sim.pipeline import CHUNK, ObjectJob, finish, prepare_job, tasks_of
from ..sim.trials import run_task
from .progress import TaskProgress

DEFAULT_CANDIDATES_PER_TASK = 4 * CHUNK  # 24 candidates: ~0.5-2 s of trials on one core


def prepare_remote(job: ObjectJob, cfg, root: str, cache_dir: str, seed: int, urdf: str, force: bool):
    """Ray task: (("skipped", None), ("ready", Prepared) or ("failed", reason), seconds it computed)."""
    started = time.perf_counter()
    return prepare_job(job, cfg, Path(root), Path(cache_dir), seed, Path(urdf), force), time.perf_counter() - started


def trials_remote(tasks: list) -> tuple[list, float]:
    """Ray task: (the results of several TrialTask chunks of one object, in order; seconds it computed)."""
    started = time.perf_counter()
    return [run_task(task) for task in tasks], time.perf_counter() - started


def batches(items: list, size: int) -> list[list]:
    """``items`` cut into lists of at most ``size``."""
    return [items[i : i + size] for i in range(0, len(items), size)]


def _reason(err: Exception) -> str:
    cause = getattr(err, "cause", None) or err
    return f"{type(cause).__name__}: {cause}"


def write_sim_config(root: Path, cfg, seed: int, workers: int) -> None:
    """sim_config.json as the plain command writes it."""
    write_json_atomic(root / "sim_config.json", {**cfg.to_dict(), "seed": seed, "workers": workers})


def run_sim(
    ray,
    jobs: list[ObjectJob],
    cfg,
    root: str | Path,
    seed: int = 0,
    cache_dir: str | Path | None = None,
    force: bool = False,
    candidates_per_task: int = DEFAULT_CANDIDATES_PER_TASK,
    retries: int = 3,
    progress: TaskProgress | None = None,
) -> dict:
    """Simulate ``jobs`` into ``root`` on the connected Ray.

    Returns {"done", "skipped", "failed", "tasks", "seconds" (wall, s), "task_seconds" (the tasks' own compute, s)}.
    """
    started = time.perf_counter()
    root = Path(root).expanduser().resolve()
    root.mkdir(parents=True, exist_ok=True)
    cache_dir = Path(cache_dir).expanduser().resolve() if cache_dir else root / "cache" / "convex"
    urdf = write_urdf(cfg.gripper, root / "cache" / "gripper")
    chunks_per_task = max(1, candidates_per_task // CHUNK)
    progress = progress or TaskProgress("sim", plain=True)
    prepare_fn = ray.remote(num_cpus=1, max_retries=retries)(prepare_remote)
    trials_fn = ray.remote(num_cpus=1, max_retries=retries)(trials_remote)
    summary = {"done": [], "skipped": [], "failed": [], "tasks": 0, "task_seconds": 0.0}
    failed: list[tuple[int, dict]] = []
    pending: dict = {}  # ObjectRef -> ("prepare", job index) | ("trials", job index, batch number)
    objects: dict[int, dict] = {}  # job index -> {"prep", "results": {batch: [...]}, "batches", "t0"}
    for index, job in enumerate(jobs):
        pending[prepare_fn.remote(job, cfg, str(root), str(cache_dir), seed, str(urdf), force)] = ("prepare", index)
        objects[index] = {"t0": time.perf_counter()}
    progress.add(len(jobs))
    try:
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=1.0)
            for ref in ready:
                kind, index, *rest = pending.pop(ref)
                job, state = jobs[index], objects[index]
                summary["tasks"] += 1
                if kind == "prepare":
                    try:
                        (status, value), seconds = ray.get(ref)
                        summary["task_seconds"] += seconds
                    except ray.exceptions.RayError as err:
                        status, value = "failed", f"prepare task failed: {_reason(err)}"
                    if status == "skipped":
                        summary["skipped"].append(job.object_id)
                    elif status == "failed":
                        failed.append((index, {"source": job.source, "reason": value}))
                        progress.note(f"error: {job.source}: {value}")
                    else:
                        groups = batches(tasks_of(value), chunks_per_task)
                        state.update(prep=value, results={}, batches=len(groups))
                        for number, group in enumerate(groups):
                            pending[trials_fn.remote(group)] = ("trials", index, number)
                        progress.add(len(groups))
                    progress.finished(f"{job.object_id} {status}")
                    continue
                if "failed" in state:
                    progress.finished(f"{job.object_id} trials (object failed)")
                    continue
                try:
                    state["results"][rest[0]], seconds = ray.get(ref)
                    summary["task_seconds"] += seconds
                except ray.exceptions.RayError as err:
                    state["failed"] = True
                    reason = f"trials failed: {_reason(err)}"
                    failed.append((index, {"source": job.source, "reason": reason}))
                    progress.note(f"error: {job.source}: {reason}")
                    progress.finished(f"{job.object_id} trials failed")
                    continue
                progress.finished(f"{job.object_id} trials {len(state['results'])}/{state['batches']}")
                if len(state["results"]) == state["batches"]:
                    results = [chunk for n in range(state["batches"]) for chunk in state["results"][n]]
                    finish(state["prep"], results, cfg, root, time.perf_counter() - state["t0"])
                    summary["done"].append(job.object_id)
                    state.pop("results")
    finally:
        summary["failed"] = [record for _, record in sorted(failed, key=lambda item: item[0])]
        write_index(root, summary["failed"])
        summary["seconds"] = time.perf_counter() - started
    return summary
