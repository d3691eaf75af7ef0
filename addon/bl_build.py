"""Building a scene plan in Blender: meshes, materials, lights, camera, world (thin bpy layer).

Every datablock made here is tagged ``obj["bingrasp"] = True`` so :func:`clear_scene`
can remove exactly what bingrasp made when the user's file must survive (the UI);
the farm resets to an empty factory scene instead, which also frees memory. The UI
builds into a collection of its own (``collection`` arguments); ``None`` is the
scene's master collection.
"""

from __future__ import annotations

import bpy
import numpy as np
from mathutils import Matrix

from ..common import frames
from ..scene import surroundings
from ..scene.plan import CameraSpec, InstanceSpec, LightSpec, ScenePlan
from . import bl_compat

TAG = "bingrasp"
GROUND_SIZE_M = surroundings.GROUND_SIZE_M


RESET_MODES = ("factory", "purge", "collection")


def reset_scene(mode: str = "factory", collection: str | None = None) -> None:
    """Start from nothing.

    ``factory`` reloads an empty factory scene (the farm); ``purge`` removes bingrasp's
    data from the whole file and purges orphans; ``collection`` removes bingrasp's
    objects in the collection named ``collection`` only and keeps the rest of the
    user's file, orphans included (the UI).
    """
    if mode not in RESET_MODES:
        raise ValueError(f"reset mode {mode!r}: use one of {', '.join(RESET_MODES)}")
    if mode == "factory":
        bpy.ops.wm.read_factory_settings(use_empty=True)
    elif mode == "collection":
        coll = bpy.data.collections.get(collection or "")
        if coll is not None:
            clear_scene(coll)
        return
    else:
        clear_scene()
    purge_orphans()


def clear_scene(collection=None) -> None:
    """Remove tagged objects (all of the file's, or only those in ``collection``) and their unused data."""
    pool = bpy.data.objects if collection is None else collection.all_objects
    for obj in [o for o in pool if o.get(TAG)]:
        data = obj.data
        bpy.data.objects.remove(obj, do_unlink=True)
        if data is not None and data.users == 0:
            owner = {bpy.types.Mesh: bpy.data.meshes, bpy.types.Light: bpy.data.lights, bpy.types.Camera: bpy.data.cameras}
            for kind, coll in owner.items():
                if isinstance(data, kind):
                    coll.remove(data)
    for mat in [m for m in bpy.data.materials if m.get(TAG) and m.users == 0]:
        bpy.data.materials.remove(mat)
    for world in [w for w in bpy.data.worlds if w.get(TAG) and w.users == 0]:
        bpy.data.worlds.remove(world)


def target_collection(name: str | None, scene=None):
    """The collection named ``name`` (created and linked to ``scene`` if needed), or None for the master collection."""
    if not name:
        return None
    scene = scene or bpy.context.scene
    coll = bpy.data.collections.get(name)
    if coll is None:
        coll = bpy.data.collections.new(name)
        coll[TAG] = True
    if coll.name not in scene.collection.children:
        scene.collection.children.link(coll)
    return coll


def purge_orphans() -> None:
    """Free datablocks without users (meshes, materials, images left from the last scene)."""
    try:
        bpy.data.orphans_purge(do_local_ids=True, do_linked_ids=True, do_recursive=True)
    except TypeError:  # older signature
        bpy.data.orphans_purge()


def to_matrix(T: np.ndarray) -> Matrix:
    return Matrix([list(map(float, row)) for row in np.asarray(T)])


def from_matrix(M) -> np.ndarray:
    return np.array([[M[r][c] for c in range(4)] for r in range(4)], dtype=float)


def make_material(spec: dict):
    mat = bpy.data.materials.new(spec.get("name", "bingrasp"))
    mat[TAG] = True
    bl_compat.ensure_nodes(mat)
    bsdf = next((n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED"), None)
    if bsdf is None:
        bsdf = mat.node_tree.nodes.new("ShaderNodeBsdfPrincipled")
        out = next(n for n in mat.node_tree.nodes if n.type == "OUTPUT_MATERIAL")
        mat.node_tree.links.new(bsdf.outputs[0], out.inputs[0])
    names = bl_compat.principled_inputs(bsdf)
    color = tuple(spec.get("base_color", (0.8, 0.8, 0.8)))
    bsdf.inputs[names["base"]].default_value = (*color, 1.0)
    bsdf.inputs[names["rough"]].default_value = float(spec.get("roughness", 0.5))
    bsdf.inputs[names["metal"]].default_value = float(spec.get("metallic", 0.0))
    mat.diffuse_color = (*color, 1.0)  # what Workbench shows
    return mat


def mesh_object(name: str, vertices: np.ndarray, faces: np.ndarray, T_world: np.ndarray, material=None, collection=None):
    """A new mesh object from arrays (vertices in metres in the object frame)."""
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(np.asarray(vertices, dtype=float).tolist(), [], np.asarray(faces, dtype=int).tolist())
    mesh.update()
    if material is not None:
        mesh.materials.append(material)
    obj = bpy.data.objects.new(name, mesh)
    obj[TAG] = True
    (collection if collection is not None else bpy.context.scene.collection).objects.link(obj)
    obj.matrix_world = to_matrix(T_world)
    return obj


def ground_mesh(table=None) -> tuple[np.ndarray, np.ndarray]:
    """What the carrier stands on: the floor (a square facing up, at z = 0 without a table) and the table slab (top at z = 0)."""
    return surroundings.ground_mesh(table)


def build_bodies(plan: ScenePlan, collection=None) -> dict:
    """Carrier, ground (floor and table: one object, two materials) and every instance as Blender objects; returns {instance id: object} (0 = ground)."""
    objects = {}
    table = getattr(plan, "table", None)
    gv, gf = ground_mesh(table)
    objects[0] = mesh_object(
        "ground", gv, gf, np.eye(4), make_material({"name": "ground", "base_color": plan.ground_color, "roughness": 0.8}), collection
    )
    if table is not None:
        objects[0].data.materials.append(make_material({"name": "table", "base_color": table.color, "roughness": table.roughness}))
        floor_faces = len(surroundings.ground_parts(table)[0][1])
        objects[0].data.polygons.foreach_set("material_index", [0] * floor_faces + [1] * (len(gf) - floor_faces))
        objects[0].data.update()
    materials = {}
    for inst in plan.all_instances():
        key = (
            inst.material.get("name"),
            tuple(inst.material.get("base_color", ())),
            inst.material.get("roughness"),
            inst.material.get("metallic"),
        )
        if key not in materials:
            materials[key] = make_material(inst.material)
        name = f"{inst.instance_id:04d}_{inst.kind}"
        objects[inst.instance_id] = mesh_object(name, inst.vertices, inst.faces, inst.T_world_obj, materials[key], collection)
        objects[inst.instance_id].pass_index = inst.instance_id
    return objects


def build_light(spec: LightSpec, index: int, collection=None):
    data = bpy.data.lights.new(f"light_{index}", spec.light_type)
    data.color = spec.color
    if spec.light_type == "SUN":
        data.energy = spec.power_w / 100.0
        data.angle = np.radians(2.0)
    else:
        data.energy = spec.power_w
    if spec.light_type == "AREA":
        data.size = max(spec.size_m, 1e-3)
    elif spec.light_type in ("POINT", "SPOT"):
        data.shadow_soft_size = spec.size_m * 0.25
    if spec.light_type == "SPOT":
        data.spot_size = spec.spot_angle_rad
        data.spot_blend = 0.3
    data[TAG] = True
    obj = bpy.data.objects.new(f"light_{index}", data)
    obj[TAG] = True
    (collection if collection is not None else bpy.context.scene.collection).objects.link(obj)
    obj.matrix_world = to_matrix(spec.T_world_light)
    return obj


def build_camera(spec: CameraSpec, collection=None):
    """A Blender camera whose image matches the pinhole ``K`` (OpenCV pixel convention) exactly."""
    scene = bpy.context.scene
    intr = spec.intrinsics
    data = bpy.data.cameras.new("camera")
    data.type = "PERSP"
    data.sensor_fit = "HORIZONTAL"
    data.sensor_width = 36.0
    data.lens = intr.fx * data.sensor_width / intr.width
    ycor = intr.fx / intr.fy  # pixel height / width in scene units
    render = scene.render
    render.resolution_x, render.resolution_y, render.resolution_percentage = intr.width, intr.height, 100
    if ycor >= 1.0:
        render.pixel_aspect_x, render.pixel_aspect_y = 1.0, ycor
    else:
        render.pixel_aspect_x, render.pixel_aspect_y = 1.0 / ycor, 1.0
    data.shift_x = (intr.width / 2.0 - intr.cx) / intr.width
    data.shift_y = ycor * (intr.cy - intr.height / 2.0) / intr.width
    data.clip_start, data.clip_end = spec.clip_start_m, spec.clip_end_m
    obj = bpy.data.objects.new("camera", data)
    obj[TAG] = True
    (collection if collection is not None else scene.collection).objects.link(obj)
    obj.matrix_world = to_matrix(np.asarray(spec.T_world_cam) @ frames.T_BLENDERCAM_OPENCV)  # OpenCV -> Blender camera axes
    scene.camera = obj
    return obj


def build_world(strength: float) -> None:
    scene = bpy.context.scene
    world = bpy.data.worlds.new("bingrasp_world")
    world[TAG] = True
    bl_compat.ensure_nodes(world)
    bg = next((n for n in world.node_tree.nodes if n.type == "BACKGROUND"), None)
    if bg is not None:
        bg.inputs[0].default_value = (0.8, 0.8, 0.8, 1.0)
        bg.inputs[1].default_value = float(strength)
    world.color = (0.8 * strength, 0.8 * strength, 0.8 * strength)
    scene.world = world


def build_lighting(plan: ScenePlan, collection=None) -> None:
    for k, light in enumerate(plan.lights):
        build_light(light, k, collection)
    build_camera(plan.camera, collection)
    build_world(plan.ambient)
    bpy.context.view_layer.update()


def apply_poses(objects: dict, instances: list) -> None:
    """Set each instance's Blender object to its current pose (``T_world_obj``: settled once physics ran)."""
    for inst in instances:
        objects[inst.instance_id].matrix_world = to_matrix(inst.T_world_obj)
    bpy.context.view_layer.update()


def import_mesh_file(path) -> tuple[np.ndarray, np.ndarray]:
    """Triangles of any mesh Blender can import (OBJ, PLY, STL), in the file's units, +z up."""
    from .mesh_io import import_mesh

    obj = import_mesh(path, "bingrasp_import")
    try:
        mesh = obj.data
        mesh.calc_loop_triangles()
        verts = np.empty(len(mesh.vertices) * 3)
        mesh.vertices.foreach_get("co", verts)
        tris = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int64)
        mesh.loop_triangles.foreach_get("vertices", tris)
        M = from_matrix(obj.matrix_world)
        v = verts.reshape(-1, 3) @ M[:3, :3].T + M[:3, 3]
        return v, tris.reshape(-1, 3)
    finally:
        data = obj.data
        bpy.data.objects.remove(obj, do_unlink=True)
        bpy.data.meshes.remove(data)


def instance_by_id(plan: ScenePlan) -> dict[int, InstanceSpec]:
    return {inst.instance_id: inst for inst in plan.all_instances()}
