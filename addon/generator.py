"""Generating annotated bin scenes: the functions the farm script and the UI call.

``prepare_run`` opens the library and the output folder once; ``generate_scene``
makes scene *i*: sample a plan from the scene's own seed stream, build it in
Blender, drop and settle the bodies, check the rules (resampling a broken scene
with the next attempt's stream), cast depth, masks and reachability rays, render
RGB, and write the scene atomically. Scene *i* always gets the same numbers, so
shards and reruns produce the same scenes.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field
from pathlib import Path

import bpy
import numpy as np

from .. import __version__
from ..common import frames, seeding
from ..common.dataset_layout import scene_id as make_scene_id
from ..common.library import GraspLibrary
from . import annotation as ann
from . import bl_build, bl_physics, bl_raycast, bl_render, carrier_geometry, reachability, scene_rules, scene_sampling
from .dataset_store import DatasetStore
from .scene_config import SceneConfig, config_to_toml
from .scene_library import PACKAGING_CLASS, load_scene_objects, read_mesh

STAGES = ("compose", "physics", "depth_masks", "reachability", "render", "write")


class SceneRejected(RuntimeError):
    """No attempt of a scene kept the rules; the message lists the last attempt's broken rules."""


@dataclass
class RunContext:
    """What every scene of a run shares (no module-level state: one context per run)."""

    config: SceneConfig
    library_root: Path
    objects: list
    class_names: list
    run_seed: int
    store: DatasetStore
    library_info: dict
    versions: dict
    carrier_mesh: tuple | None = None
    reset_mode: str = "factory"
    warnings: list = field(default_factory=list)


@dataclass
class SceneResult:
    scene_index: int
    scene_id: str
    skipped: bool
    timings: dict = field(default_factory=dict)
    attempts: int = 0
    n_grasps: int = 0
    n_reachable: int = 0


def _library_digest(root: Path, objects) -> str:
    h = hashlib.sha256((root / "index.json").read_bytes())
    for obj in objects:
        h.update(obj.object_id.encode() + obj.mesh_sha256.encode())
    return h.hexdigest()


def prepare_run(config: SceneConfig, library_root, out_root, run_seed: int, scene_count: int = 0, reset_mode: str = "factory", warn=print) -> RunContext:
    """Open the grasp library and the dataset folder (writes dataset.json and config.toml)."""
    library_root = Path(library_root).expanduser().resolve()
    library = GraspLibrary(library_root)
    objects, class_names = load_scene_objects(library, config.objects.object_ids, mesh_reader=_mesh_reader, warn=warn)
    store = DatasetStore(out_root)
    try:
        lib_path = str(library_root.relative_to(store.root))
    except ValueError:
        lib_path = str(library_root)
    simulated = library.index.get("generator", {}).get("simulated", True)
    library_info = {"path": lib_path, "simulated": bool(simulated), "objects": {o.object_id: o.mesh_sha256 for o in objects}}
    versions = {"bingrasp": __version__, "blender": bpy.app.version_string, "annotation": ann.FORMAT_VERSION[ann.SCENE_ANNOTATION]}
    carrier_mesh = None
    if config.carrier.source == "mesh":
        v, f = _mesh_reader(Path(config.carrier.mesh_path).expanduser())
        carrier_mesh = carrier_geometry.prepare_mesh(v * config.carrier.mesh_scale_to_m, f)
    config_text = config_to_toml(config)
    meta = {"format": "bingrasp.dataset", "seed": int(run_seed), "library": library_info, "library_sha256": _library_digest(library_root, objects),
            "versions": versions, "scene_count": int(scene_count), "classes": class_names}
    store.open_run(meta, config_text)
    return RunContext(config, library_root, objects, class_names, int(run_seed), store, library_info, versions, carrier_mesh, reset_mode)


def _mesh_reader(path: Path):
    return read_mesh(path) if path.suffix.lower() == ".obj" else bl_build.import_mesh_file(path)


def _compose(ctx: RunContext, index: int, attempt: int):
    rng = seeding.derive_rng(ctx.run_seed, "scene", index, "attempt", attempt)
    plan = scene_sampling.sample_plan(ctx.config, ctx.objects, rng, attempt, ctx.carrier_mesh)
    bl_build.reset_scene(ctx.reset_mode)
    objects = bl_build.build_bodies(plan)
    return plan, objects


def _scene_rays(plan, blocks: bool) -> bl_raycast.SceneRays:
    gv, gf = bl_build.ground_mesh()
    bodies = [(0, gv, gf, np.eye(4))] + [(i.instance_id, i.vertices, i.faces, i.T_world_obj) for i in plan.all_instances()]
    transparent = [] if blocks else [i.instance_id for i in plan.instances if i.category == "packaging"]
    return bl_raycast.SceneRays(bodies, transparent_ids=transparent, ground_id=0)


def _settle(plan, objects, cfg):
    gsize = bl_build.GROUND_SIZE_M
    boxes = [(np.array([gsize, gsize, 0.1]), frames.make_transform(None, (0.0, 0.0, -0.05)))]
    mesh_ids = []
    if plan.carrier.source == "procedural" and cfg.physics.carrier_proxy_m > 0:
        boxes += carrier_geometry.collision_boxes(plan.carrier, cfg.physics.carrier_proxy_m)
    else:
        mesh_ids.append(plan.carrier_instance.instance_id)
    return bl_physics.settle(objects, plan.all_instances(), cfg.physics, cfg.objects.collision_shape, boxes, mesh_ids)


def build_settled_scene(ctx: RunContext, index: int, timings: dict):
    """Compose, settle and check scene ``index``; returns (plan, blender objects, rays, attempts)."""
    cfg = ctx.config
    broken = []
    for attempt in range(cfg.objects.max_attempts):
        t0 = time.perf_counter()
        plan, objects = _compose(ctx, index, attempt)
        t1 = time.perf_counter()
        result = _settle(plan, objects, cfg)
        rays = _scene_rays(plan, cfg.packaging.blocks_grasps)
        broken = scene_rules.check_rules(plan.carrier, plan.instances, cfg.objects, rays.penetration_depth)
        t2 = time.perf_counter()
        timings["compose"] = timings.get("compose", 0.0) + (t1 - t0)
        timings["physics"] = timings.get("physics", 0.0) + (t2 - t1)
        if not broken:
            plan.settle = result
            return plan, objects, rays, attempt + 1
    raise SceneRejected(f"scene {index}: {cfg.objects.max_attempts} attempts broke the rules, last: {'; '.join(broken[:3])}; "
                        "lower [objects] total_count or [packaging] counts, or raise [objects] max_attempts")


def _reachability(ctx: RunContext, plan, rays, visible_ids):
    cfg = ctx.config.reachability
    by_id = {i.instance_id: i for i in plan.all_instances()}
    classifier = reachability.HitClassifier({k: v.category for k, v in by_id.items()}, plan.carrier.floor_z, plan.carrier_instance.instance_id)
    objects = {o.object_id: o for o in ctx.objects}
    T_cam_world = frames.invert(plan.camera.T_world_cam)
    records = []
    for inst in plan.instances:
        if inst.category != "object":
            continue
        obj = objects[inst.object_id]
        g = obj.grasps
        if not len(g.grasp_ids):
            continue
        gripper = reachability.Gripper.from_config(cfg, obj.gripper)
        T_world_grasp = np.einsum("ij,njk->nik", inst.T_world_obj, g.T_obj_grasp)
        verdict = reachability.classify_grasps(T_world_grasp, g.width_m, np.full(len(g.width_m), inst.instance_id), visible_ids,
                                               rays.cast, classifier, gripper, cfg, plan.camera)
        records += ann.grasp_records(T_cam_world, inst, g, T_world_grasp, verdict, plan.camera.K, gripper.finger_width)
    return records


def _scene_metadata(plan):
    counts = {}
    for inst in plan.instances:
        if inst.category == "packaging":
            counts.setdefault(inst.kind, []).append(inst)
    packaging = {"items": [{"kind": kind, "count": len(items), "material": {"name": items[0].material["name"], "owner": "packaging",
                                                                          "base_color": list(items[0].material["base_color"]),
                                                                          "roughness": items[0].material["roughness"]}}
                           for kind, items in counts.items()]}
    c = plan.carrier
    depth = c.height - c.floor
    carrier = dict(c.to_dict(), kind=f"{c.source}_carrier", inner_size_m=[float(2 * h) for h in c.inner_half(c.rim_z)] + [float(depth)],
                   material={"name": "carrier_plastic", "base_color": list(c.color), "roughness": c.roughness})
    materials = [{"owner": "floor", "name": "ground", "base_color": list(plan.ground_color), "roughness": 0.8}]
    seen = set()
    for inst in plan.instances:
        m = inst.material
        key = (m["name"], tuple(m["base_color"]))
        if key not in seen:
            seen.add(key)
            materials.append({"owner": inst.category, "name": m["name"], "base_color": list(m["base_color"]), "roughness": m["roughness"], "metallic": m.get("metallic", 0.0)})
    return carrier, packaging, materials


def generate_scene(ctx: RunContext, index: int, force: bool = False) -> SceneResult:
    """Make and write scene ``index`` unless it is complete (``force``: redo it)."""
    store, cfg = ctx.store, ctx.config
    sid = make_scene_id(index)
    if store.is_complete(index) and not force:
        return SceneResult(index, sid, skipped=True)
    timings = {k: 0.0 for k in STAGES}
    plan, objects, rays, attempts = build_settled_scene(ctx, index, timings)
    t0 = time.perf_counter()
    bl_build.build_lighting(plan)
    timings["compose"] += time.perf_counter() - t0

    t0 = time.perf_counter()
    depth, inst_mask = rays.render_depth(plan.camera)
    class_of = np.zeros(max(i.instance_id for i in plan.all_instances()) + 1, dtype=np.uint16)
    for inst in plan.all_instances():
        class_of[inst.instance_id] = inst.class_id
    class_mask = class_of[inst_mask]
    ids = [i.instance_id for i in plan.all_instances()]
    visible_now = set(np.unique(inst_mask).tolist()) - {0}
    unoccluded = {i: rays.unoccluded_pixels(plan.camera, i) for i in ids if i in visible_now}
    stats = ann.instance_stats(inst_mask, ids, unoccluded)
    timings["depth_masks"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    visible_ids = {i for i in ids if stats[i]["visible_pixels"] > 0}
    grasps = _reachability(ctx, plan, rays, visible_ids)
    timings["reachability"] = time.perf_counter() - t0

    scene_seed = seeding.derive_int_seed(ctx.run_seed, "scene", index)
    tmp = store.begin_scene(index)
    try:
        t0 = time.perf_counter()
        render_used = bl_render.configure(bpy.context.scene, cfg.render, scene_seed)
        if render_used["rgb"]:
            bl_render.render_rgb(bpy.context.scene, tmp / ann.FILES["rgb"])
        timings["render"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        carrier, packaging, materials = _scene_metadata(plan)
        render_used.update(depth_png_scale_m=cfg.render.depth_png_scale_m, depth_source="bvh_ray_cast", mask_source="bvh_ray_cast")
        settle = plan.settle
        doc = ann.build_annotation(
            scene_index=index, scene_id=sid, run_seed=ctx.run_seed, scene_seed=scene_seed, versions=ctx.versions, library=ctx.library_info,
            camera=plan.camera, class_names=ctx.class_names, carrier=carrier, packaging=packaging,
            lights=[light.to_dict() for light in plan.lights], render=render_used, instances=plan.all_instances(), stats=stats, grasps=grasps,
            extra={"materials": materials, "physics": {"attempts": attempts, "frames": settle.frames, "settled": settle.settled,
                                                       "max_speed_m_s": settle.max_speed_m_s}, "ambient": plan.ambient},
        )
        store.write_arrays(tmp, depth, inst_mask, class_mask, cfg.render.depth_png_scale_m, cfg.render.png_compression)
        store.commit_scene(tmp, index, doc)
        timings["write"] = time.perf_counter() - t0
    except BaseException:
        store.abandon_scene(tmp)
        raise
    n_reach = sum(1 for g in grasps if g["reachable"])
    return SceneResult(index, sid, skipped=False, timings=timings, attempts=attempts, n_grasps=len(grasps), n_reachable=n_reach)


__all__ = ["RunContext", "SceneRejected", "SceneResult", "STAGES", "generate_scene", "prepare_run", "build_settled_scene", "PACKAGING_CLASS"]
