"""The picking benchmark's rounds, in this process or shared by worker processes.

Every round is a world of its own, fixed by (seed, mode, round index) and the planner
(sim/picking/bench.run_fresh_round; the planners keep no state between calls), so the
rounds can run in any process and order: the logs come back in the order of the jobs,
and the figures are the same for any number of workers. A worker builds its planners
once (loading the GG-CNN checkpoint), runs GG-CNN on one torch thread (the workers
share the cores) and writes its URDFs into a folder of its own.
"""

from __future__ import annotations

import multiprocessing
import tempfile
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass


@dataclass(frozen=True)
class RoundSpec:
    """What every round of one benchmark run shares: the world, the bins and the planners (by name)."""

    config: object  # sim/picking/world.PickingConfig
    bins: object  # plan_view.SceneBins, or None for the classic world
    planner_names: tuple
    checkpoint: str | None
    grasp_depth_m: float
    flips: bool
    seed: int
    objects_per_round: int


@dataclass(frozen=True)
class RoundJob:
    planner: str
    mode: str
    round_index: int


class _Worker:
    """One process's planners and URDF folder, built once from a :class:`RoundSpec`."""

    def __init__(self, spec: RoundSpec, planners: dict | None = None):
        from .cli import build_planners

        self.spec = spec
        self.planners = (
            planners if planners is not None else build_planners(spec.planner_names, spec.checkpoint, spec.grasp_depth_m, spec.flips)
        )
        self._urdf_dir = tempfile.TemporaryDirectory(prefix="bingrasp_picking_")

    def run(self, job: RoundJob):
        from ..sim.picking.bench import run_fresh_round

        s = self.spec
        return run_fresh_round(
            s.config, self._urdf_dir.name, self.planners[job.planner], job.mode, job.round_index, s.seed, s.objects_per_round, bins=s.bins
        )

    def close(self) -> None:
        self._urdf_dir.cleanup()


_process_worker: _Worker | None = None  # the worker of a pool process (set by its initializer, one per process)


def _start_worker(spec: RoundSpec) -> None:
    global _process_worker
    from ..model.engine import set_threads

    set_threads(1)
    _process_worker = _Worker(spec)


def _run_in_worker(job: RoundJob):
    return _process_worker.run(job)


def run_rounds(spec: RoundSpec, jobs: list[RoundJob], workers: int = 1, planners: dict | None = None) -> Iterator:
    """The RoundLog of every job, in the order of ``jobs``: here (``workers`` 1, with ``planners`` if given) or in
    ``workers`` processes (started fresh, "spawn": torch's and PyBullet's threads do not survive a fork)."""
    if workers <= 1:
        worker = _Worker(spec, planners)
        try:
            for job in jobs:
                yield worker.run(job)
        finally:
            worker.close()
        return
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_start_worker, initargs=(spec,)) as pool:
        yield from pool.map(_run_in_worker, jobs)
