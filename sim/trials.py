"""Running the trials of candidates in a worker: adaptive counts, one reused PyBullet world per process.

A task is a chunk of one object's candidates. Each candidate draws its trials from
its own stream ``derive_rng(seed, object_id, grasp_id)``, so results do not depend on
how candidates are chunked or on the number of workers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..common.seeding import derive_rng
from .config import TrialPhysicsConfig, TrialsConfig
from .gripper import GripperSpec
from .parameters import G, ParameterIntervals, sample_params
from .stats import needs_more_trials, quality, robustness, wilson_interval
from .world import GraspWorld, ObjectBody


@dataclass(frozen=True)
class TrialTask:
    object_id: str
    body: ObjectBody
    intervals: ParameterIntervals
    candidates: tuple  # of (grasp_id, T_obj_grasp (4x4 list), open_width_m, width_m)
    trials: TrialsConfig
    physics: TrialPhysicsConfig
    gripper: GripperSpec
    urdf_path: str
    seed: int


@lru_cache(maxsize=2)
def worker_world(gripper: GripperSpec, physics: TrialPhysicsConfig, urdf_path: str) -> GraspWorld:
    """The process's PyBullet world for these settings (created once, reused by every task)."""
    return GraspWorld(gripper, physics, urdf_path)


def shake_accel(physics: TrialPhysicsConfig) -> float:
    """Peak acceleration of the shake (m/s^2)."""
    return physics.shake_amplitude_m * (2 * math.pi * physics.shake_hz) ** 2


def run_candidate(
    world: GraspWorld,
    T_obj_grasp,
    open_width: float,
    width: float,
    intervals: ParameterIntervals,
    cfg: TrialsConfig,
    rng: np.random.Generator,
    accel: float,
) -> tuple[list, dict, float]:
    """Trials of one candidate (at least ``min_trials``; more while uncertain): (trials, stats, quality)."""
    T = np.asarray(T_obj_grasp, dtype=float)
    records, outcomes, difficulty = [], [], []
    n_next = cfg.min_trials
    while n_next > 0:
        for params in sample_params(intervals, rng, n_next):
            out = world.run_trial(T, open_width, width, params)
            rec = params.to_dict()
            rec["success"] = bool(out.success)
            rec["failure"] = out.failure
            records.append(rec)
            outcomes.append(out.success)
            difficulty.append(params.load_ratio(G + accel))
        k, n = int(sum(outcomes)), len(outcomes)
        n_next = min(cfg.batch, cfg.max_trials - n) if needs_more_trials(k, n, cfg.thresholds, cfg.confidence, cfg.max_trials) else 0
    k, n = int(sum(outcomes)), len(outcomes)
    low, high = wilson_interval(k, n, cfg.confidence)
    robust = robustness(np.array(outcomes), np.array(difficulty))
    stats = {
        "n_trials": n,
        "n_success": k,
        "success_rate": round(k / n, 5),
        "wilson_low": round(low, 5),
        "wilson_high": round(high, 5),
        "confidence": cfg.confidence,
        "robustness": round(robust, 5),
    }
    return records, stats, quality(k, n, robust, cfg.confidence)


def run_task(task: TrialTask) -> list[tuple[str, list, dict, float]]:
    """All candidates of a task: [(grasp_id, trials, stats, quality)]."""
    world = worker_world(task.gripper, task.physics, task.urdf_path)
    world.load_object(task.body)
    accel = shake_accel(task.physics)
    out = []
    for grasp_id, T, open_width, width in task.candidates:
        rng = derive_rng(task.seed, "trials", task.object_id, grasp_id)
        records, stats, q = run_candidate(world, T, open_width, width, task.intervals, task.trials, rng, accel)
        out.append((grasp_id, records, stats, q))
    return out
