"""Generating annotated bin scenes: the functions the farm script and the UI call.

``prepare_run`` opens the library and the output folder once; ``generate_scene``
makes scene *i*: sample a plan from the scene's own seed stream, build it in
Blender, drop and settle the bodies, check the rules (resampling a broken scene
with the next attempt's stream), cast depth, masks and reachability rays, render
RGB, and write the scene atomically. Scene *i* always gets the same numbers, so
shards and reruns produce the same scenes.

The UI shares these steps: ``prepare_context`` (a run without an output folder),
``build_scene`` (compose, settle, light: what "Compose Bin" puts in the file) and
:mod:`.observation` (depth, masks, visibility, and the verdict of every grasp, also for
poses an artist changed by hand). The writing step (observe, check, render, write a built
scene) is :func:`.scene_writer.write_scene`.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field
from pathlib import Path

import bpy
import numpy as np

from ..common import frames, seeding
from ..common.dataset_layout import scene_id as make_scene_id
from ..common.library import GraspLibrary, LibraryError
from ..common.version import __version__
from ..scene import annotation as ann
from ..scene import carrier_geometry, surroundings
from ..scene import rules as scene_rules
from ..scene import sampling as scene_sampling
from ..scene import spawn as compose_spawn
from ..scene.config import SceneConfig, config_to_toml
from ..scene.dataset_writer import DatasetStore
from ..scene.library import PACKAGING_CLASS, PLAIN_MESH_SUFFIXES, load_scene_objects, read_mesh
from . import bl_build, bl_physics
from .observation import scene_rays
from .scene_writer import write_scene

STAGES = ("compose", "physics", "depth_masks", "reachability", "render", "write")


class SceneRejected(RuntimeError):
    """No attempt of a scene kept the rules; the message lists the last attempt's broken rules."""


@dataclass
class RunContext:
    """What every scene of a run shares (no module-level state: one context per run).

    ``store`` is None for a run without an output folder (the UI's Compose Bin);
    ``collection`` names the collection scenes are built into (None: the scene's own).
    """

    config: SceneConfig
    library_root: Path
    objects: list
    class_names: list
    run_seed: int
    library_info: dict
    versions: dict
    store: DatasetStore | None = None
    carrier_mesh: tuple | None = None
    reset_mode: str = "factory"
    collection: str | None = None
    warnings: list = field(default_factory=list)
    skipped_objects: list = field(default_factory=list)  # [{"object_id", "reason"}] library objects left out
    distractor_meshes: list = field(default_factory=list)  # (name, verts, faces) of [distractors] mesh_folder
    distractor_class: int | None = None  # class id of 'distractor' (None: no distractors in this run)


@dataclass
class BuiltScene:
    """A composed, settled and lit scene in Blender: the plan, its objects by instance id and the ray caster."""

    plan: object
    objects: dict
    rays: object
    attempts: int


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


def prepare_context(
    config: SceneConfig, library_root, run_seed: int, reset_mode: str = "factory", collection: str | None = None, warn=print
) -> RunContext:
    """Open the grasp library (and a mesh carrier) for a run; no output folder is touched."""
    library_root = Path(library_root).expanduser().resolve()
    library = GraspLibrary(library_root)
    skipped: list = []
    objects, class_names = load_scene_objects(library, config.objects.object_ids, mesh_reader=_mesh_reader, warn=warn, skipped=skipped)
    simulated = library.index.get("generator", {}).get("simulated", True)
    library_info = {"path": str(library_root), "simulated": bool(simulated), "objects": {o.object_id: o.mesh_sha256 for o in objects}}
    versions = {"bingrasp": __version__, "blender": bpy.app.version_string, "annotation": ann.FORMAT_VERSION[ann.SCENE_ANNOTATION]}
    carrier_mesh = None
    if config.carrier.source == "mesh":
        v, f = _mesh_reader(Path(config.carrier.mesh_path).expanduser())
        carrier_mesh = carrier_geometry.prepare_mesh(v * config.carrier.mesh_scale_to_m, f)
    distractor_meshes, distractor_class = [], None
    if config.distractors.enabled:
        distractor_class, class_names = len(class_names), [*class_names, "distractor"]
        if config.distractors.source == "mesh_folder":
            distractor_meshes = surroundings.load_mesh_folder(
                config.distractors.mesh_folder, config.distractors.mesh_scale_to_m, _mesh_reader
            )
    return RunContext(
        config,
        library_root,
        objects,
        class_names,
        int(run_seed),
        library_info,
        versions,
        carrier_mesh=carrier_mesh,
        reset_mode=reset_mode,
        collection=collection,
        skipped_objects=skipped,
        distractor_meshes=distractor_meshes,
        distractor_class=distractor_class,
    )


def prepare_run(
    config: SceneConfig,
    library_root,
    out_root,
    run_seed: int,
    scene_count: int = 0,
    reset_mode: str = "factory_once",
    warn=print,
    collection: str | None = None,
    strict: bool = False,
) -> RunContext:
    """Open the grasp library and the dataset folder (writes dataset.json and config.toml).

    ``reset_mode``: one of bl_build.RESET_MODES for every scene, or ``factory_once`` (the
    farm's default): empty factory settings now, then "purge" between scenes (~4 ms instead
    of ~45 ms a scene; resident memory stays flat over 200 scenes either way).
    Library objects that cannot be read are skipped and listed in dataset.json
    (``skipped_objects``); ``strict`` refuses them before the output folder is touched.
    """
    if reset_mode == "factory_once":
        bl_build.reset_scene("factory")
        reset_mode = "purge"
    ctx = prepare_context(config, library_root, run_seed, reset_mode, collection, warn)
    if strict and ctx.skipped_objects:
        raise LibraryError(
            f"{ctx.library_root}: {len(ctx.skipped_objects)} library object(s) cannot be read "
            f"({', '.join(o['object_id'] for o in ctx.skipped_objects)}; see above) and --strict is set; "
            "fix or resimulate them, or drop --strict to render without them"
        )
    store = DatasetStore(out_root)
    try:
        ctx.library_info["path"] = str(ctx.library_root.relative_to(store.root))
    except ValueError:
        pass
    meta = {
        "format": "bingrasp.dataset",
        "seed": int(run_seed),
        "library": ctx.library_info,
        "library_sha256": _library_digest(ctx.library_root, ctx.objects),
        "versions": ctx.versions,
        "scene_count": int(scene_count),
        "classes": ctx.class_names,
        "skipped_objects": ctx.skipped_objects,
    }
    store.open_run(meta, config_to_toml(config))
    ctx.store = store
    return ctx


def _mesh_reader(path: Path):
    return read_mesh(path) if path.suffix.lower() in PLAIN_MESH_SUFFIXES else bl_build.import_mesh_file(path)


def _compose(ctx: RunContext, index: int, attempt: int):
    rng = seeding.derive_rng(ctx.run_seed, "scene", index, "attempt", attempt)
    plan = scene_sampling.sample_plan(ctx.config, ctx.objects, rng, attempt, ctx.carrier_mesh, ctx.distractor_meshes, ctx.distractor_class)
    if ctx.config.physics.spawn == "packed":
        spawn_rng = seeding.derive_rng(ctx.run_seed, "scene", index, "attempt", attempt, "spawn")
        physics = ctx.config.physics
        box_kinds = [
            kind
            for kind, shape in (("flips", physics.flips_collision_shape), ("crumpled", physics.crumpled_collision_shape))
            if shape == "BOX"
        ]
        compose_spawn.pack_release_poses(
            plan.instances, plan.carrier, spawn_rng, physics.spawn_gap_m, box_kinds=box_kinds, box_padding=physics.box_padding
        )
    bl_build.reset_scene(ctx.reset_mode, ctx.collection)
    objects = bl_build.build_bodies(plan, bl_build.target_collection(ctx.collection))
    return plan, objects


def _settle(plan, objects, cfg):
    gsize = bl_build.GROUND_SIZE_M
    boxes = [(np.array([gsize, gsize, 0.1]), frames.make_transform(None, (0.0, 0.0, -0.05)))]
    mesh_ids = []
    if plan.carrier.source == "procedural" and cfg.physics.carrier_proxy_m > 0:
        boxes += carrier_geometry.collision_boxes(plan.carrier, cfg.physics.carrier_proxy_m)
    else:
        mesh_ids.append(plan.carrier_instance.instance_id)
    kind_shapes = {"flips": cfg.physics.flips_collision_shape, "crumpled": cfg.physics.crumpled_collision_shape}
    return bl_physics.settle(objects, plan.all_instances(), cfg.physics, cfg.objects.collision_shape, boxes, mesh_ids, kind_shapes)


def build_settled_scene(ctx: RunContext, index: int, timings: dict):
    """Compose, settle and check scene ``index``; returns (plan, blender objects, rays, attempts)."""
    cfg = ctx.config
    broken = []
    for attempt in range(cfg.objects.max_attempts):
        t0 = time.perf_counter()
        plan, objects = _compose(ctx, index, attempt)
        t1 = time.perf_counter()
        result = _settle(plan, objects, cfg)
        rays = scene_rays(plan, cfg.packaging.blocks_grasps)
        broken = scene_rules.check_rules(plan.carrier, plan.instances + plan.surroundings, cfg.objects, rays.penetration_depth, plan.table)
        t2 = time.perf_counter()
        timings["compose"] = timings.get("compose", 0.0) + (t1 - t0)
        timings["physics"] = timings.get("physics", 0.0) + (t2 - t1)
        if not broken:
            plan.settle = result
            return plan, objects, rays, attempt + 1
    raise SceneRejected(
        f"scene {index}: {cfg.objects.max_attempts} attempts broke the rules, last: {'; '.join(broken[:3])}; "
        "lower [objects] total_count or [packaging] counts, or raise [objects] max_attempts"
    )


def build_scene(ctx: RunContext, index: int, timings: dict | None = None) -> BuiltScene:
    """Scene ``index`` composed, settled and lit in Blender (lights, camera, world): the farm's and the UI's one path."""
    timings = {} if timings is None else timings
    plan, objects, rays, attempts = build_settled_scene(ctx, index, timings)
    t0 = time.perf_counter()
    bl_build.build_lighting(plan, bl_build.target_collection(ctx.collection))
    timings["compose"] = timings.get("compose", 0.0) + time.perf_counter() - t0
    return BuiltScene(plan, objects, rays, attempts)


def generate_scene(ctx: RunContext, index: int, force: bool = False) -> SceneResult:
    """Make and write scene ``index`` unless it is complete (``force``: redo it)."""
    store = ctx.store
    sid = make_scene_id(index)
    if store is None:
        raise ValueError("generate_scene needs a run with an output folder: use prepare_run, not prepare_context")
    if store.is_complete(index) and not force:
        return SceneResult(index, sid, skipped=True)
    timings = {k: 0.0 for k in STAGES}
    built = build_scene(ctx, index, timings)
    grasps = write_scene(ctx, index, built, timings)
    n_reach = sum(1 for g in grasps if g["reachable"])
    return SceneResult(index, sid, skipped=False, timings=timings, attempts=built.attempts, n_grasps=len(grasps), n_reachable=n_reach)


__all__ = [
    "BuiltScene",
    "RunContext",
    "SceneRejected",
    "SceneResult",
    "STAGES",
    "build_scene",
    "build_settled_scene",
    "generate_scene",
    "prepare_context",
    "prepare_run",
    "PACKAGING_CLASS",
]
