"""The writing step of a generated scene: what a built scene looks like to the camera, and the files of it.

:func:`write_scene` takes a scene :func:`generator.build_scene` composed, settled and lit,
and casts depth, instance and class masks (:func:`observation.observe`), checks every
library grasp (:func:`observation.reachability_records`) and labels the executable ones,
renders RGB, reads the depth through the configured sensors, and writes the annotation and
arrays into the dataset atomically (a failed write leaves nothing behind). The render and
sensor seeds are scene *i*'s own (``derive_int_seed(run_seed, "scene", i)``).
"""

from __future__ import annotations

import time

import bpy
import numpy as np

from ..common import seeding
from ..common.dataset_layout import scene_id as make_scene_id
from ..scene import annotation as ann
from ..scene import labels as scene_labels
from ..scene import sampling as scene_sampling
from ..scene import sensor_depth
from . import bl_render
from .observation import observe, reachability_records

__all__ = ["write_scene"]


def write_scene(ctx, index: int, built, timings: dict) -> list:
    """Observe, check, render and write scene ``index`` of run ``ctx`` (a generator.RunContext with a store) from
    ``built`` (a generator.BuiltScene); adds the stages' seconds to ``timings``; returns the grasp records."""
    store, cfg = ctx.store, ctx.config
    sid = make_scene_id(index)
    plan, rays, attempts = built.plan, built.rays, built.attempts

    t0 = time.perf_counter()
    seen = observe(rays, plan.camera, plan.all_instances())
    depth, inst_mask, stats = seen.depth, seen.instance_mask, seen.stats
    class_of = np.zeros(max(i.instance_id for i in plan.all_instances()) + 1, dtype=np.uint16)
    for inst in plan.all_instances():
        class_of[inst.instance_id] = inst.class_id
    class_mask = class_of[inst_mask]
    timings["depth_masks"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    grasps = _reachability(ctx, plan, rays, seen.visible_ids)
    carrier_pixels = np.isin(inst_mask, [i.instance_id for i in plan.all_instances() if i.category == "carrier"])
    label_rules = {"executable": scene_labels.label_executable(grasps, depth, plan.camera.K, carrier_pixels)}  # decided once, here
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
        readings = sensor_depth.sensor_readings(depth, plan.camera.K, cfg.camera.sensor_depth, scene_seed)
        sensor_files = {name: sensor_depth.sensor_file(name) for name in readings}
        doc = ann.build_annotation(
            scene_index=index,
            scene_id=sid,
            run_seed=ctx.run_seed,
            scene_seed=scene_seed,
            versions=ctx.versions,
            library=ctx.library_info,
            camera=plan.camera,
            class_names=ctx.class_names,
            carrier=carrier,
            packaging=packaging,
            lights=[light.to_dict() for light in plan.lights],
            render=render_used,
            instances=plan.all_instances(),
            stats=stats,
            grasps=grasps,
            extra={
                "materials": materials,
                "physics": {
                    "attempts": attempts,
                    "frames": settle.frames,
                    "settled": settle.settled,
                    "max_speed_m_s": settle.max_speed_m_s,
                },
                "ambient": plan.ambient,
                "labels": label_rules,
                **scene_sampling.plan_metadata(plan),
            },
            sensor_files=sensor_files,
        )
        store.write_arrays(
            tmp,
            depth,
            inst_mask,
            class_mask,
            cfg.render.depth_png_scale_m,
            cfg.render.png_compression,
            sensor_depths={sensor_files[name]: reading for name, reading in readings.items()},
        )
        store.commit_scene(tmp, index, doc)
        timings["write"] = time.perf_counter() - t0
    except BaseException:
        store.abandon_scene(tmp)
        raise
    return grasps


def _reachability(ctx, plan, rays, visible_ids):
    categories = {i.instance_id: i.category for i in plan.all_instances()}
    return reachability_records(
        ctx.config.reachability,
        {o.object_id: o for o in ctx.objects},
        plan.instances,
        categories,
        plan.carrier.floor_z,
        plan.carrier_instance.instance_id,
        plan.camera,
        rays,
        visible_ids,
    )


def _scene_metadata(plan):
    counts = {}
    for inst in plan.instances:
        if inst.category == "packaging":
            counts.setdefault(inst.kind, []).append(inst)
    packaging = {
        "items": [
            {
                "kind": kind,
                "count": len(items),
                "material": {
                    "name": items[0].material["name"],
                    "owner": "packaging",
                    "base_color": list(items[0].material["base_color"]),
                    "roughness": items[0].material["roughness"],
                },
            }
            for kind, items in counts.items()
        ]
    }
    c = plan.carrier
    depth = c.height - c.floor
    carrier = dict(
        c.to_dict(),
        kind=f"{c.source}_carrier",
        inner_size_m=[float(2 * h) for h in c.inner_half(c.rim_z)] + [float(depth)],
        material={"name": "carrier_plastic", "base_color": list(c.color), "roughness": c.roughness},
    )
    materials = [{"owner": "floor", "name": "ground", "base_color": list(plan.ground_color), "roughness": 0.8}]
    seen = set()
    for inst in plan.instances:
        m = inst.material
        key = (m["name"], tuple(m["base_color"]))
        if key not in seen:
            seen.add(key)
            materials.append(
                {
                    "owner": inst.category,
                    "name": m["name"],
                    "base_color": list(m["base_color"]),
                    "roughness": m["roughness"],
                    "metallic": m.get("metallic", 0.0),
                }
            )
    return carrier, packaging, materials
