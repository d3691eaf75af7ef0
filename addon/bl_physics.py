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

from ..scene import shapes
from ..scene.config import PhysicsConfig
from .bl_build import mesh_object, to_matrix

MIN_MASS_KG = 0.001


@dataclass(frozen=True)
class SettleResult:
    frames: int
    settled: bool
    max_speed_m_s: float


def _add_bodies(objs, kind: str) -> None:
    """Rigid bodies of type ``kind`` for all of ``objs`` in one operator call (one per object rebuilds the depsgraph each time: ~3 ms each)."""
    if not objs:
        return
    with bpy.context.temp_override(
        object=objs[0], active_object=objs[0], selected_objects=list(objs), selected_editable_objects=list(objs)
    ):
        bpy.ops.rigidbody.objects_add(type=kind)
    missing = [o.name for o in objs if o.rigid_body is None]
    if missing:
        raise RuntimeError(f"Blender made no rigid body for {', '.join(missing[:5])}")


def _set_body(obj, shape: str, mass: float, friction: float, restitution: float, margin: float, passive: bool) -> None:
    rb = obj.rigid_body
    rb.collision_shape = shape
    rb.mass = max(float(mass), MIN_MASS_KG)
    rb.friction = float(friction)
    rb.restitution = float(restitution)
    rb.use_margin = True
    rb.collision_margin = float(margin)
    if passive:
        rb.mesh_source = "BASE"


def _check_box_centred(inst) -> None:
    """Blender's BOX shape is the mesh's bounding box centred on the object origin: refuse a mesh whose box is elsewhere."""
    v = np.asarray(inst.vertices, dtype=float)
    lo, hi = v.min(axis=0), v.max(axis=0)
    if np.abs(lo + hi).max() > 1e-6 * max(float(np.abs(v).max()), 1e-9):
        raise ValueError(
            f"instance {inst.instance_id} ({inst.kind}): a BOX collision shape needs a mesh whose bounding box is centred on "
            "its origin (Blender centres the box there); use CONVEX_HULL for it"
        )


def _orthonormal(T: np.ndarray) -> np.ndarray:
    """``T`` with its rotation re-orthonormalised (matrices from Blender are float32) and no scale."""
    u, _, vt = np.linalg.svd(T[:3, :3])
    out = np.array(T, dtype=float, copy=True)
    out[:3, :3] = u @ vt
    return out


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


def settle(
    objects: dict, instances: list, cfg: PhysicsConfig, shape: str = "CONVEX_HULL", static_boxes=(), static_mesh_ids=(), kind_shapes=None
) -> SettleResult:
    """Simulate until the bodies rest; writes ``T_world_settled`` into each dynamic InstanceSpec (the drop pose stays).

    ``static_boxes``: (size, T_world) passive collision boxes (hidden, removed afterwards);
    ``static_mesh_ids``: objects that collide as passive triangle meshes;
    ``kind_shapes``: {instance kind: collision shape} overriding ``shape`` (e.g. ``{"flips": "BOX"}``);
    BOX bodies collide as their bounding box grown by ``cfg.box_padding``.
    """
    kind_shapes = dict(kind_shapes or {})
    dynamic = [inst for inst in instances if inst.dynamic]
    boxed = [inst for inst in dynamic if kind_shapes.get(inst.kind, shape) == "BOX"]
    for inst in boxed:
        _check_box_centred(inst)
    for inst in boxed:  # Blender's BOX is the bounding box: grown, it keeps the mesh clear of what it rests on (undone at the end)
        objects[inst.instance_id].scale = (1.0 + cfg.box_padding,) * 3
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
    static_meshes = [objects[i] for i in static_mesh_ids]
    _add_bodies(proxies + static_meshes, "PASSIVE")
    _add_bodies([objects[inst.instance_id] for inst in dynamic], "ACTIVE")
    for obj in proxies:
        _set_body(obj, "BOX", 1.0, 0.6, 0.0, cfg.collision_margin_m, True)
    for obj in static_meshes:
        _set_body(obj, "MESH", 1.0, 0.6, 0.0, cfg.collision_margin_m, True)
    for inst in dynamic:
        obj = objects[inst.instance_id]
        _set_body(
            obj,
            kind_shapes.get(inst.kind, shape),
            max(inst.mass_kg, cfg.min_mass_kg),
            inst.friction,
            inst.restitution,
            cfg.collision_margin_m,
            False,
        )
        rb = obj.rigid_body
        rb.linear_damping = cfg.linear_damping
        rb.angular_damping = cfg.angular_damping
        rb.use_deactivation = True
        rb.deactivate_linear_velocity = cfg.sleep_speed_m_s
        rb.deactivate_angular_velocity = cfg.sleep_angular_rad_s
    scene.frame_set(1)
    obs = [objects[inst.instance_id] for inst in dynamic]
    depsgraph = bpy.context.evaluated_depsgraph_get()

    def poses():
        return np.array([o.evaluated_get(depsgraph).matrix_world for o in obs], dtype=float).reshape(-1, 4, 4)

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
        obj = objects[inst.instance_id]
        obj.rotation_mode = "QUATERNION"  # Euler angles lose ~1e-3 rad in float32 near 90 deg pitch (a cube lying on its side)
        obj.matrix_world = to_matrix(_orthonormal(T))
    bpy.context.view_layer.update()
    for inst in dynamic:  # the pose Blender renders, to float32 precision, is the annotated one
        inst.T_world_settled = _orthonormal(np.array(objects[inst.instance_id].matrix_world, dtype=float))
    return SettleResult(frames=frame, settled=settled, max_speed_m_s=0.0 if not dynamic else speed_max)
