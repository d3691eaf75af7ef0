"""What the camera sees of a built scene and what the hand can reach in it, by ray casting in Blender's BVH.

``scene_rays`` builds the caster of a plan's bodies; ``observe`` casts depth and instance masks and
counts each instance's visible and unoccluded pixels; ``reachability_records`` gives every grasp of
every object instance its verdict (scene/reachability.py) as annotation records. The farm script and
the UI (also for poses an artist changed by hand) share them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common import frames
from ..scene import annotation as ann
from ..scene import reachability, silhouette, surroundings
from . import bl_build, bl_raycast


@dataclass
class Observation:
    """What the camera sees: depth (m), instance mask, per-instance pixel stats, ids with visible pixels."""

    depth: np.ndarray
    instance_mask: np.ndarray
    stats: dict
    visible_ids: set


def scene_rays(plan, blocks: bool) -> bl_raycast.SceneRays:
    """The ray caster of a plan's bodies at their current poses (ground or table as body 0); packaging is transparent unless it ``blocks``."""
    table = getattr(plan, "table", None)
    gv, gf = bl_build.ground_mesh(table)
    bodies = [(0, gv, gf, np.eye(4))] + [(i.instance_id, i.vertices, i.faces, i.T_world_obj) for i in plan.all_instances()]
    transparent = [] if blocks else [i.instance_id for i in plan.instances if i.category == "packaging"]
    ground = None if table is None else (lambda origin, dirs: surroundings.ground_distances(table, origin, dirs))
    return bl_raycast.SceneRays(bodies, transparent_ids=transparent, ground_id=0, ground_distances=ground)


def unoccluded_pixels(rays, camera, inst_id: int) -> int:
    """Pixels the instance would cover alone: projected for meshes of few triangles (same count, faster), else ray cast."""
    vertices, faces = rays.bodies[inst_id]
    if len(faces) <= silhouette.MAX_TRIANGLES:
        count = silhouette.unoccluded_pixels(vertices, faces, camera)
        if count is not None:
            return count
    return rays.unoccluded_pixels(camera, inst_id)


def observe(rays, camera, instances) -> Observation:
    """Depth and instance mask by ray casting from ``camera``; per-instance stats and the visible ids."""
    depth, inst_mask = rays.render_depth(camera)
    ids = [i.instance_id for i in instances]
    visible_now = set(np.unique(inst_mask).tolist()) - {0}
    unoccluded = {i: unoccluded_pixels(rays, camera, i) for i in ids if i in visible_now}
    stats = ann.instance_stats(inst_mask, ids, unoccluded)
    visible_ids = {i for i in ids if stats[i]["visible_pixels"] > 0}
    return Observation(depth, inst_mask, stats, visible_ids)


def reachability_records(
    cfg, scene_objects: dict, instances, categories: dict, floor_z: float, carrier_id: int, camera, rays, visible_ids
) -> list:
    """Annotation records of every grasp of every object instance, with its reachability verdict.

    ``cfg``: ReachabilityConfig; ``scene_objects``: object id -> SceneObject (``grasps``,
    ``gripper``); ``instances``: InstanceSpec with current ``T_world_obj``;
    ``categories``: instance id -> category of every body the rays can hit;
    ``floor_z``: world height of the carrier's inner floor.
    """
    classifier = reachability.HitClassifier(categories, floor_z, carrier_id)
    T_cam_world = frames.invert(camera.T_world_cam)
    records = []
    for inst in instances:
        if inst.category != "object" or inst.object_id not in scene_objects:
            continue
        obj = scene_objects[inst.object_id]
        g = obj.grasps
        if not len(g.grasp_ids):
            continue
        gripper = reachability.Gripper.from_config(cfg, obj.gripper)
        T_world_grasp = np.einsum("ij,njk->nik", inst.T_world_obj, g.T_obj_grasp)
        verdict = reachability.classify_grasps(
            T_world_grasp, g.width_m, np.full(len(g.width_m), inst.instance_id), visible_ids, rays.cast, classifier, gripper, cfg, camera
        )
        records += ann.grasp_records(T_cam_world, inst, g, T_world_grasp, verdict, camera.K, gripper.finger_width)
    return records
