"""Rounds of closed-loop picking: render depth, ask the planner, execute the best grasp, repeat.

A planner is ``planner(depth_m, K, rng, workspace_mask) -> [(T_cam_grasp, width_m), ...]``,
best first; ``workspace_mask`` marks the pixels over the carrier's inside (the same crop
for every planner). A round ends when the carrier is empty, the planner proposes nothing, two grasps fail
in a row, or ``max_attempts`` is reached. Scenes are fixed by the seed of the round,
so every planner faces the same scenes; :func:`run_fresh_round` also gives each round a
world of its own, so nothing that ran before changes the physics of a round.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...common.seeding import derive_rng
from .objects import sample_objects
from .world import PickingWorld


@dataclass
class Attempt:
    """One executed grasp: the depth image it was planned on and what happened."""

    depth: np.ndarray
    T_cam_grasp: np.ndarray
    width_m: float
    success: bool
    reason: str = ""  # GraspOutcome.reason: "picked" or the failure class
    outcome: object = None  # the GraspOutcome


@dataclass
class RoundLog:
    mode: str
    round_index: int
    placed: int
    attempts: list = field(default_factory=list)
    removed: int = 0
    end_reason: str = ""

    @property
    def successes(self) -> int:
        return sum(a.success for a in self.attempts)


def run_fresh_round(
    config, urdf_dir, planner, mode: str, round_index: int, seed: int, objects_per_round: int, bins=None, **kwargs
) -> RoundLog:
    """:func:`run_round` in a world of its own: what ran before (other planners, other rounds) cannot
    change the outcome through PyBullet's body ids, contact caches or solver state.

    ``bins``: None for the classic world (world.py's own carrier, pile and packed rows), or
    an object with ``build_world(config, urdf_dir, mode, round_index, seed, objects_per_round)``
    that returns a filled world (plan_view.SceneBins: the scene sampler's bins).
    """
    if bins is None:
        world = PickingWorld(config, urdf_dir)
        try:
            return run_round(world, planner, mode, round_index, seed, objects_per_round, **kwargs)
        finally:
            world.close()
    world = bins.build_world(config, urdf_dir, mode, round_index, seed, objects_per_round)
    try:
        return pick_round(world, planner, mode, round_index, seed, **kwargs)
    finally:
        world.close()


def run_round(
    world: PickingWorld, planner, mode: str, round_index: int, seed: int, objects_per_round: int, max_attempts: int = 0, keep_depth: int = 3
) -> RoundLog:
    """One round of ``mode`` ("pile" or "packed") in the classic world; the scene depends only on (seed, mode, round_index)."""
    scene_rng = derive_rng(seed, "picking", mode, round_index)
    world.fill(sample_objects(objects_per_round, scene_rng), mode, scene_rng)
    return pick_round(world, planner, mode, round_index, seed, max_attempts, keep_depth)


def pick_round(
    world: PickingWorld, planner, mode: str, round_index: int, seed: int, max_attempts: int = 0, keep_depth: int = 3
) -> RoundLog:
    """Empty a filled ``world`` with ``planner``: render, plan, execute the best grasp, until the round ends."""
    log = RoundLog(mode=mode, round_index=round_index, placed=len(world.objects))
    sensor_rng = derive_rng(seed, "picking-sensor", mode, round_index)
    planner_rng = derive_rng(seed, "picking-planner", mode, round_index)
    failures_in_row = 0
    max_attempts = max_attempts or 2 * log.placed + 2
    while True:
        if not world.objects:
            log.end_reason = "cleared"
            break
        if len(log.attempts) >= max_attempts:
            log.end_reason = "attempt limit"
            break
        depth = world.render_depth(sensor_rng)
        proposals = planner(depth, world.config.K, planner_rng, world.workspace_mask(depth))
        if not proposals:
            log.end_reason = "no proposal"
            break
        T_cam_grasp, width_m = proposals[0]
        T_world_grasp = world.config.T_world_cam @ np.asarray(T_cam_grasp)
        outcome = world.grasp(T_world_grasp, float(width_m))
        success = outcome.success
        log.attempts.append(
            Attempt(
                depth if len(log.attempts) < keep_depth else None, np.asarray(T_cam_grasp), float(width_m), success, outcome.reason, outcome
            )
        )
        if success:
            log.removed += 1
            failures_in_row = 0
        else:
            failures_in_row += 1
            if failures_in_row >= 2:
                log.end_reason = "two failures in a row"
                break
        world.remove_outside()
    return log
