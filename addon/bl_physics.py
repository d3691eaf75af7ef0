"""Dropping and settling the bodies with Blender's rigid-body simulation (thin bpy layer).

The carrier and the ground are passive (triangle-mesh and box shapes), objects and
packaging active (convex hulls by default). Frames are stepped one by one; the run
stops once every body has moved slower than the thresholds for ``settle_frames``
frames in a row, or at ``frame_cap``. The settled poses are then made the objects'
own transforms and the rigid-body world is removed, so nothing moves afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass

import bpy
import numpy as np

from . import shapes
from .bl_build import from_matrix, mesh_object, to_matrix
from .scene_config import PhysicsConfig

MIN_MASS_KG = 0.001


@dataclass(frozen=True)
class SettleResult:
    frames: int
    settled: bool
    max_speed_m_s: float


def _add_body(obj, kind: str, shape: str, mass: float, friction: float, restitution: float, margin: float) -> None:
    with bpy.context.temp_override(object=obj, active_object=obj, selected_objects=[obj], selected_editable_objects=[obj]):
        bpy.ops.rigidbody.object_add(type=kind)
    rb = obj.rigid_body
    rb.collision_shape = shape
    rb.mass = max(float(mass), MIN_MASS_KG)
    rb.friction = float(friction)
    rb.restitution = float(restitution)
    rb.use_margin = True
    rb.collision_margin = float(margin)
    if kind == "PASSIVE":
        rb.mesh_source = "BASE"


def _rotation_angle(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """Angle of the relative rotation Ra^T Rb for stacks (N, 3, 3)."""
    trace = np.einsum("nji,nji->n", Ra, Rb)
    return np.arccos(np.clip((trace - 1.0) / 2.0, -1.0, 1.0))


def _proxy(size, T):
    v, f = shapes.box(size)
    obj = mesh_object("collision_proxy", v, f, T)
    obj.hide_render = True
    obj.display_type = "WIRE"
    return obj


def settle(objects: dict, instances: list, cfg: PhysicsConfig, shape: str = "CONVEX_HULL", static_boxes=(), static_mesh_ids=()) -> SettleResult:
    """Simulate until the bodies rest; writes the settled ``T_world_obj`` into each InstanceSpec.

    ``static_boxes``: (size, T_world) passive collision boxes (hidden, removed afterwards);
    ``static_mesh_ids``: objects that collide as passive triangle meshes.
    """
    scene = bpy.context.scene
    if scene.rigidbody_world is None:
        with bpy.context.temp_override(scene=scene):
            bpy.ops.rigidbody.world_add()
    rbw = scene.rigidbody_world
    rbw.enabled = True
    if hasattr(rbw, "substeps_per_frame"):
        rbw.substeps_per_frame = cfg.substeps
    rbw.solver_iterations = cfg.solver_iterations
    scene.render.fps, scene.render.fps_base = cfg.fps, 1.0
    scene.frame_start, scene.frame_end = 1, cfg.frame_cap + 1
    rbw.point_cache.frame_start, rbw.point_cache.frame_end = 1, cfg.frame_cap + 1
    proxies = [_proxy(size, T) for size, T in static_boxes]
    for obj in proxies:
        _add_body(obj, "PASSIVE", "BOX", 1.0, 0.6, 0.0, cfg.collision_margin_m)
    for inst_id in static_mesh_ids:
        _add_body(objects[inst_id], "PASSIVE", "MESH", 1.0, 0.6, 0.0, cfg.collision_margin_m)
    dynamic = [inst for inst in instances if inst.dynamic]
    for inst in dynamic:
        _add_body(objects[inst.instance_id], "ACTIVE", shape, inst.mass_kg, inst.friction, inst.restitution, cfg.collision_margin_m)
        rb = objects[inst.instance_id].rigid_body
        rb.use_deactivation = True
        rb.deactivate_linear_velocity = cfg.sleep_speed_m_s
        rb.deactivate_angular_velocity = cfg.sleep_angular_rad_s
    scene.frame_set(1)
    obs = [objects[inst.instance_id] for inst in dynamic]
    depsgraph = bpy.context.evaluated_depsgraph_get()

    def poses():
        return np.array([from_matrix(o.evaluated_get(depsgraph).matrix_world) for o in obs]).reshape(-1, 4, 4)

    prev = poses()
    slow, frame, settled, speed_max = 0, 1, False, float("inf")
    for frame in range(2, cfg.frame_cap + 2):
        scene.frame_set(frame)
        cur = poses()
        if len(cur) == 0:
            settled = True
            break
        speed = np.linalg.norm(cur[:, :3, 3] - prev[:, :3, 3], axis=1) * cfg.fps
        spin = _rotation_angle(prev[:, :3, :3], cur[:, :3, :3]) * cfg.fps
        speed_max = float(speed.max())
        prev = cur
        if frame > cfg.min_frames and speed_max < cfg.settle_speed_m_s and float(spin.max()) < cfg.settle_angular_rad_s:
            slow += 1
            if slow >= cfg.settle_frames:
                settled = True
                break
        else:
            slow = 0
    final = prev
    with bpy.context.temp_override(scene=scene):
        bpy.ops.rigidbody.world_remove()
    scene.frame_set(1)
    for obj in proxies:
        mesh = obj.data
        bpy.data.objects.remove(obj, do_unlink=True)
        bpy.data.meshes.remove(mesh)
    for inst, T in zip(dynamic, final):
        R = T[:3, :3]
        u, _, vt = np.linalg.svd(R)  # re-orthonormalise (float32 matrices)
        T = T.copy()
        T[:3, :3] = u @ vt
        inst.T_world_obj = T
        objects[inst.instance_id].matrix_world = to_matrix(T)
    bpy.context.view_layer.update()
    return SettleResult(frames=frame, settled=settled, max_speed_m_s=0.0 if not dynamic else speed_max)
