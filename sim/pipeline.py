"""A simulation run: objects in, skeleton, candidates, trials (N worker processes), library out.

The main process prepares one object after the other (mesh, convex parts,
skeleton, candidates) while the worker pool runs the trials of the objects before
it. Finished objects are written as soon as their last trials return; a rerun skips
objects whose file exists with the same source, seed and settings. A broken
object is reported with its path and reason and the batch goes on.
"""

from __future__ import annotations

import multiprocessing
import re
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from ..common import schemas
from ..common.seeding import derive_rng
from . import procedural
from .builtins import BUILTINS, builtin_mesh
from .candidates import generate_candidates
from .config import SimConfig, config_hash
from .decompose import convex_parts, decomposition_method
from .gripper import write_urdf
from .library_writer import generator_info, grasp_record, read_existing_object, write_index, write_mesh_copy, write_object
from .meshes import MeshError, ObjectMesh, load_object_mesh, object_from_trimesh
from .parameters import derive_intervals
from .progress import Progress
from .skeleton import skeletonize
from .trials import TrialTask, run_task
from .world import ObjectBody

CHUNK = 6  # candidates per worker task


@dataclass(frozen=True)
class ObjectJob:
    object_id: str
    source: str  # a mesh path or builtin:<name>
    unit: str | None = None

    @property
    def name(self) -> str:
        return self.object_id


def _safe_id(text: str) -> str:
    ident = re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("._-") or "object"
    return ident[:100] if ident[0].isalnum() else "o" + ident[:99]


def make_jobs(meshes: list[str], unit: str | None, builtin_names: list[str] | None) -> list[ObjectJob]:
    """Jobs for mesh paths (or ``builtin:<name>`` / a bare built-in name); all built-ins when empty."""
    if not meshes:
        names = builtin_names or list(BUILTINS)
        return [ObjectJob(n, f"builtin:{n}") for n in names]
    jobs, seen = [], set()
    for item in meshes:
        if item.startswith("procedural:"):
            jobs += [job for job in procedural_jobs(item) if job.object_id not in seen]
            seen.update(job.object_id for job in jobs)
            continue
        if item.startswith("builtin:") or (item in BUILTINS and not Path(item).exists()):
            name = item.split(":", 1)[-1]
            source, ident = f"builtin:{name}", _safe_id(name)
        else:
            source, ident = str(Path(item).expanduser()), _safe_id(Path(item).stem)
        base, k = ident, 2
        while ident in seen:
            ident, k = f"{base}_{k}", k + 1
        seen.add(ident)
        jobs.append(ObjectJob(ident, source, unit))
    return jobs


def procedural_jobs(spec: str) -> list[ObjectJob]:
    """Jobs of ``procedural:N`` or ``procedural:N@SEED`` (N generated objects of sim/procedural.py, seed 0 by default)."""
    text = spec.split(":", 1)[1]
    count_text, _, seed_text = text.partition("@")
    try:
        count, seed = int(count_text), int(seed_text or 0)
    except ValueError:
        raise MeshError(f"{spec}: write procedural:N or procedural:N@SEED, e.g. procedural:40@0") from None
    if not 1 <= count <= 10000 or seed < 0:
        raise MeshError(f"{spec}: in procedural:N@SEED, N must be 1 to 10000 and SEED >= 0")
    families = procedural.FAMILIES
    return [ObjectJob(f"proc_{families[k % len(families)]}_{k:03d}", f"procedural:{seed}:{k}") for k in range(count)]


def load_job_mesh(job: ObjectJob, cfg: SimConfig) -> ObjectMesh:
    if job.source.startswith("procedural:"):
        _, seed, k = job.source.split(":")
        obj = procedural.object_at(int(seed), int(k))
        return object_from_trimesh(obj.mesh, obj.object_id, job.source, cfg.objects, cfg.gripper.stroke_m)
    if job.source.startswith("builtin:"):
        name = job.source.split(":", 1)[1]
        if name not in BUILTINS:
            raise MeshError(f"{job.source}: no such built-in object; `python -m bingrasp.sim builtins` lists them")
        return object_from_trimesh(builtin_mesh(name), name, job.source, cfg.objects, cfg.gripper.stroke_m)
    return load_object_mesh(job.source, cfg.objects, cfg.gripper.stroke_m, unit=job.unit, name=job.object_id)


@dataclass
class Prepared:
    job: ObjectJob
    doc: dict  # the object document without grasps
    candidates: list
    task_base: dict


def mass_properties(obj: ObjectMesh) -> tuple[np.ndarray, tuple, float]:
    """Centre of mass frame (principal axes) in the object frame, inertia per kg, bounding radius."""
    mesh = obj.mesh if (obj.mesh.is_watertight and obj.mesh.volume > 0) else obj.mesh.convex_hull
    mass = float(mesh.mass) if mesh.mass > 0 else 1.0
    T = np.eye(4)
    T[:3, 3] = mesh.center_mass
    components, vectors = np.linalg.eigh(mesh.moment_inertia / mass)
    if np.linalg.det(vectors) < 0:
        vectors[:, 2] *= -1
    T[:3, :3] = vectors
    radius = float(np.max(np.linalg.norm(obj.mesh.vertices - mesh.center_mass, axis=1)))
    return T, tuple(float(max(c, 1e-9)) for c in components), radius


def prepare(job: ObjectJob, obj: ObjectMesh, cfg: SimConfig, root: Path, cache_dir: Path, seed: int, urdf: Path) -> Prepared:
    """Everything before the trials for one object."""
    timings = {}
    t0 = time.perf_counter()
    parts = convex_parts(obj.mesh, cfg.objects, cache_dir, seed=seed & 0x7FFFFFFF)
    timings["decomposition_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    skel = skeletonize(obj.mesh, cfg.skeleton, cfg.gripper.finger_width_m, derive_rng(seed, "skeleton", job.object_id))
    timings["skeleton_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    candidates, cstats = generate_candidates(
        obj.mesh, skel.centres, cfg.gripper, cfg.candidates, derive_rng(seed, "candidates", job.object_id)
    )
    timings["candidates_s"] = time.perf_counter() - t0
    T_obj_com, inertia, radius = mass_properties(obj)
    intervals = derive_intervals(obj.volume_m3(), cfg.gripper, cfg.trials)
    mesh_rel, mesh_sha = write_mesh_copy(root, job.object_id, obj.mesh)
    body = ObjectBody(
        key=f"{job.object_id}:{obj.source_sha256}",
        part_files=tuple(str(p) for p in parts),
        T_obj_com=T_obj_com,
        inertia_per_kg=inertia,
        radius_m=radius,
    )
    doc = {
        "format": "bingrasp.grasp_library_object",
        "version": schemas.FORMAT_VERSION[schemas.GRASP_LIBRARY_OBJECT],
        "object_id": job.object_id,
        "name": obj.name,
        "generator": generator_info(),
        "mesh": {
            "path": mesh_rel,
            "source": obj.source,
            "sha256": mesh_sha,
            "source_sha256": obj.source_sha256,
            "unit": obj.unit,
            "scale_to_m": obj.scale_to_m,
            "extents_m": np.round(obj.mesh.extents, 6).tolist(),
            "volume_m3": round(obj.volume_m3(), 9),
            "watertight": obj.watertight,
            "repairs": obj.repairs,
            "collision_parts": len(parts),
            "decomposition": decomposition_method(parts),
            "T_obj_com": np.round(T_obj_com, 7).tolist(),
        },
        "gripper": cfg.gripper.library_dict(),
        "skeleton": {
            "method": skel.method,
            "points": np.round(skel.points, 6).tolist(),
            "centres": np.round(skel.centres, 6).tolist(),
            "area_ratio": round(skel.area_ratio, 5),
            "iterations": skel.iterations,
        },
        "parameters": intervals.to_dict(),
        "seed": int(seed),
        "sim_settings": {**cfg.to_dict(), "config_hash": config_hash(cfg)},
        "candidate_search": cstats,
        "timings": timings,
    }
    task_base = dict(
        object_id=job.object_id,
        body=body,
        intervals=intervals,
        trials=cfg.trials,
        physics=cfg.physics,
        gripper=cfg.gripper,
        urdf_path=str(urdf),
        seed=int(seed),
    )
    return Prepared(job, doc, candidates, task_base)


def tasks_of(prep: Prepared) -> list[TrialTask]:
    items = [(c.grasp_id, c.T_obj_grasp.tolist(), c.open_width_m, c.width_m) for c in prep.candidates]
    return [TrialTask(candidates=tuple(items[i : i + CHUNK]), **prep.task_base) for i in range(0, len(items), CHUNK)]


def summarise(grasps: list[dict], cfg: SimConfig) -> dict:
    rates = np.array([g["stats"]["success_rate"] for g in grasps]) if grasps else np.zeros(0)
    n_trials = int(sum(g["stats"]["n_trials"] for g in grasps))
    return {
        "num_candidates": len(grasps),
        "num_trials": n_trials,
        "mean_success_rate": round(float(rates.mean()), 5) if len(rates) else None,
        "share_below_50": round(float((rates < 0.5).mean()), 5) if len(rates) else None,
        "share_above_90": round(float((rates > 0.9).mean()), 5) if len(rates) else None,
        "config_hash": config_hash(cfg),
    }


def finish(prep: Prepared, results: list, cfg: SimConfig, root: Path, seconds: float) -> dict:
    by_id = {gid: (trials, stats, q) for chunk in results for gid, trials, stats, q in chunk}
    grasps = []
    for cand in prep.candidates:
        trials, stats, q = by_id[cand.grasp_id]
        grasps.append(grasp_record(cand, trials, stats, q))
    doc = dict(prep.doc)
    doc["grasps"] = grasps
    doc["timings"] = {**doc["timings"], "total_s": round(seconds, 3)}
    doc["timings"] = {k: round(v, 3) for k, v in doc["timings"].items()}
    doc["summary"] = summarise(grasps, cfg)
    write_object(root, doc)
    return doc


def is_complete(root: Path, job: ObjectJob, obj: ObjectMesh, cfg: SimConfig, seed: int) -> bool:
    doc = read_existing_object(root, job.object_id)
    if doc is None:
        return False
    mesh = doc.get("mesh", {})
    return (
        doc.get("seed") == seed
        and mesh.get("source_sha256") == obj.source_sha256
        and doc.get("summary", {}).get("config_hash") == config_hash(cfg)
        and (root / mesh.get("path", "missing")).is_file()
    )


def prepare_job(
    job: ObjectJob, cfg: SimConfig, root: Path, cache_dir: Path, seed: int, urdf: Path, force: bool = False, on_prepare=None
) -> tuple[str, Prepared | str | None]:
    """One object up to its trials: ("skipped", None), ("ready", Prepared) or ("failed", reason).

    Shared by ``run`` and the Ray tasks of farm/, so both skip, prepare and fail alike. The linear algebra runs on
    one BLAS thread: with more, the rounding of the skeleton, k-means and mass properties depends on the thread
    count, and so would the library (Ray workers run with OMP_NUM_THREADS=1; a plain run had all cores).
    """
    with threadpool_limits(limits=1):
        return _prepare_job(job, cfg, root, cache_dir, seed, urdf, force, on_prepare)


def _prepare_job(job, cfg, root, cache_dir, seed, urdf, force, on_prepare):
    try:
        obj = load_job_mesh(job, cfg)
        if not force and is_complete(root, job, obj, cfg, seed):
            return "skipped", None
        if on_prepare is not None:
            on_prepare()
        prep = prepare(job, obj, cfg, root, cache_dir, seed, urdf)
        if not prep.candidates:
            raise MeshError(
                f"{job.source}: no feasible grasp candidate (tried {prep.doc['candidate_search']['poses_tried']} poses: "
                f"{prep.doc['candidate_search']['rejected']}); is the object larger than the gripper's stroke?"
            )
    except Exception as err:
        return "failed", str(err) if isinstance(err, MeshError) else f"{type(err).__name__}: {err}"
    return "ready", prep


def run(
    jobs: list[ObjectJob],
    cfg: SimConfig,
    root: str | Path,
    workers: int = 1,
    seed: int = 0,
    cache_dir: str | Path | None = None,
    progress: Progress | None = None,
    force: bool = False,
) -> dict:
    """Simulate ``jobs`` into the library folder ``root``; returns {"done": [...], "skipped": [...], "failed": [...]}."""
    root = Path(root).expanduser().resolve()
    root.mkdir(parents=True, exist_ok=True)
    cache_dir = Path(cache_dir) if cache_dir else root / "cache" / "convex"
    urdf = write_urdf(cfg.gripper, root / "cache" / "gripper")
    progress = progress or Progress(len(jobs), json_lines=False)
    summary = {"done": [], "skipped": [], "failed": []}
    started = time.perf_counter()
    pool = multiprocessing.get_context("spawn").Pool(workers) if workers > 1 else None
    running: dict[str, tuple] = {}  # object_id -> (index, prep, async results, t0)

    def collect(block: bool):
        for oid in list(running):
            index, prep, asyncs, t0 = running[oid]
            done = sum(a.ready() for a in asyncs)
            progress.object(oid, index, min(len(prep.candidates), done * CHUNK), len(prep.candidates), "trials")
            if done < len(asyncs) and not block:
                continue
            try:
                results = [a.get() for a in asyncs]
                finish(prep, results, cfg, root, time.perf_counter() - t0)
                summary["done"].append(oid)
                progress.object(oid, index, len(prep.candidates), len(prep.candidates), "written")
            except Exception as err:  # a crash in the physics of one object must not stop the batch
                summary["failed"].append({"source": prep.job.source, "reason": f"trials failed: {type(err).__name__}: {err}"})
                progress.error(oid, prep.job.source, f"trials failed: {err}")
            del running[oid]

    try:
        for index, job in enumerate(jobs):
            t0 = time.perf_counter()
            state, prep = prepare_job(
                job,
                cfg,
                root,
                cache_dir,
                seed,
                urdf,
                force,
                on_prepare=lambda job=job, index=index: progress.object(job.object_id, index, 0, 0, "prepare"),
            )
            if state == "skipped":
                summary["skipped"].append(job.object_id)
                progress.object(job.object_id, index, 0, 0, "skipped")
                continue
            if state == "failed":
                summary["failed"].append({"source": job.source, "reason": prep})
                progress.error(job.object_id, job.source, prep)
                continue
            tasks = tasks_of(prep)
            if pool is None:
                results = []
                for k, task in enumerate(tasks):
                    results.append(run_task(task))
                    progress.object(job.object_id, index, min(len(prep.candidates), (k + 1) * CHUNK), len(prep.candidates), "trials")
                running[job.object_id] = (index, prep, [_Done(r) for r in results], t0)
            else:
                running[job.object_id] = (index, prep, [pool.apply_async(run_task, (t,)) for t in tasks], t0)
            collect(block=pool is None)
        while running:
            collect(block=False)
            if running:
                time.sleep(0.2)
    finally:
        if pool is not None:
            pool.close()
            pool.join()
        write_index(root, summary["failed"])
        progress.finished(len(summary["done"]), len(summary["failed"]), str(root), time.perf_counter() - started)
    return summary


class _Done:
    """An already computed result with the AsyncResult interface used by ``collect``."""

    def __init__(self, value):
        self._value = value

    def ready(self) -> bool:
        return True

    def get(self):
        return self._value
