"""Composition in the user's file: what the Composition panel's operators call (bpy).

* :func:`compose_bin` builds scene *i* of a run into the collection "BinGrasp Bin"
  with :func:`generator.build_scene`, the farm's own composition and physics, and
  tags what it made so the scene can be read back after the artist changed it.
* :func:`check_reachability` reads the collection back from Blender (poses, meshes
  and camera as they are now, objects the artist moved or added included) and runs
  :func:`observation.reachability_records`, the farm's own verdict.
* :func:`render_preview` renders the scene camera once with a render preset.
* :class:`DatasetJob` renders scenes of a run with ``prepare_run`` and
  ``generate_scene`` in a scene of its own, so the user's scene is left alone.

Frames: world z up; ``T_world_cam`` is the OpenCV camera (common/frames.py).
"""

from __future__ import annotations

import dataclasses
import json
import tempfile
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import bpy
import numpy as np

from ..common import frames, seeding
from ..common.library import GraspLibrary, LibraryError, grasp_arrays
from ..scene.builtin_library import ensure_builtin_library
from ..scene.config import RENDER_PRESETS, RenderConfig, SceneConfig
from ..scene.plan import CameraSpec, InstanceSpec
from ..scene.sensors import Intrinsics
from . import bl_build, bl_render
from .generator import SceneRejected, build_scene, generate_scene, prepare_context, prepare_run
from .library_browser import LIBRARY_PROP, OBJECT_ID_PROP, REACHABILITY_PROP
from .observation import observe, reachability_records

COLLECTION_NAME = "BinGrasp Bin"
WORK_SCENE_NAME = "BinGrasp Dataset"
PREVIEW_IMAGE_NAME = "BinGrasp Preview"
INSTANCE_PROP = "bingrasp_instance_id"
CATEGORY_PROP = "bingrasp_category"
FLOOR_Z_PROP = "bingrasp_floor_z"  # carrier: inner floor height in the carrier's frame (m)
SCALE_TOLERANCE = 1e-4


class ComposeError(RuntimeError):
    """The file cannot be composed, checked or rendered as asked; the message says what to change."""


# ------------------------------------------------------------------ library
def builtin_library_dir() -> Path:
    """Where the built-in primitive library lives for the UI (the extension's user folder, else the temp folder)."""
    try:
        return Path(bpy.utils.extension_path_user(__package__.rpartition(".")[0], path="builtin_library", create=True))
    except (ValueError, AttributeError, RuntimeError, OSError):
        return Path(tempfile.gettempdir()) / "bingrasp_builtin_library"


def resolve_library(candidates, use_builtin: bool, builtin_dir: Path | None = None) -> Path:
    """The grasp library folder: the first non-empty candidate (Blender paths), or the built-in shapes."""
    if use_builtin:
        return ensure_builtin_library(builtin_dir or builtin_library_dir())
    for folder in candidates:
        if folder:
            root = Path(bpy.path.abspath(folder)).expanduser()
            GraspLibrary(root)  # a clear LibraryError for a missing or broken folder
            return root.resolve()
    raise LibraryError(
        "no grasp library folder set: choose one in the Composition panel, the Grasp Library panel or the add-on "
        "preferences, or tick Built-in Shapes"
    )


def with_render_preset(config: SceneConfig, preset: str) -> SceneConfig:
    """``config`` with the render section's preset keys set from ``preset`` (the other keys kept)."""
    if preset not in RENDER_PRESETS:
        raise ComposeError(f"render preset {preset!r} is not one of {', '.join(RENDER_PRESETS)}")
    render = dataclasses.replace(config.render, **RENDER_PRESETS[preset], preset=preset)
    return dataclasses.replace(config, render=render)


# ------------------------------------------------------------------ compose
@dataclass(frozen=True)
class ComposeResult:
    collection: str
    objects: int
    packaging: int
    attempts: int
    settled: bool
    frames: int


def compose_bin(config: SceneConfig, library_root, seed: int, index: int, scene=None, warn=print) -> ComposeResult:
    """Build scene ``index`` of run ``seed`` into the collection "BinGrasp Bin" of ``scene`` (replacing an earlier one)."""
    scene = scene or bpy.context.scene
    if scene.rigidbody_world is not None:
        raise ComposeError(
            f"scene {scene.name!r} has a rigid body world of its own; Compose Bin settles the bin in one it removes "
            "afterwards. Compose in a new scene, or remove the rigid body world (Scene properties > Rigid Body World)"
        )
    if scene.world is not None and not scene.world.get(bl_build.TAG):
        scene.world.use_fake_user = True  # the bin brings its own world; keep the user's for later
    ctx = prepare_context(config, library_root, seed, reset_mode="collection", collection=COLLECTION_NAME, warn=warn)
    with bpy.context.temp_override(scene=scene, view_layer=scene.view_layers[0]):
        built = build_scene(ctx, index)
        _tag(built, ctx, scene, seed, index)
    plan = built.plan
    return ComposeResult(
        COLLECTION_NAME,
        sum(i.category == "object" for i in plan.instances),
        sum(i.category == "packaging" for i in plan.instances),
        built.attempts,
        bool(plan.settle.settled),
        int(plan.settle.frames),
    )


def _tag(built, ctx, scene, seed, index) -> None:
    plan = built.plan
    coll = bpy.data.collections[COLLECTION_NAME]
    coll["bingrasp_seed"], coll["bingrasp_scene_index"], coll["bingrasp_library"] = int(seed), int(index), str(ctx.library_root)
    built.objects[0][INSTANCE_PROP], built.objects[0][CATEGORY_PROP] = 0, "ground"
    for inst in plan.all_instances():
        obj = built.objects[inst.instance_id]
        obj[INSTANCE_PROP], obj[CATEGORY_PROP] = int(inst.instance_id), inst.category
        if inst.category == "object":
            obj[OBJECT_ID_PROP], obj[LIBRARY_PROP] = inst.object_id, str(ctx.library_root)
        elif inst.category == "carrier":
            obj[FLOOR_Z_PROP] = float(plan.carrier.floor_z)
    if scene.camera is not None:
        scene.camera[CATEGORY_PROP] = "camera"


# ------------------------------------------------------------------ reading the file back
def intrinsics_from_camera(cam_data, render) -> Intrinsics:
    """Pinhole intrinsics of a Blender camera (the inverse of bl_build.build_camera; horizontal sensor fit)."""
    scale = render.resolution_percentage / 100.0
    width, height = int(round(render.resolution_x * scale)), int(round(render.resolution_y * scale))
    ycor = render.pixel_aspect_y / render.pixel_aspect_x
    sensor = cam_data.sensor_width if cam_data.sensor_fit != "VERTICAL" else cam_data.sensor_height * width / height
    fx = cam_data.lens * width / sensor
    cx = width / 2.0 - cam_data.shift_x * width
    cy = height / 2.0 + cam_data.shift_y * width / ycor
    return Intrinsics(fx, fx / ycor, cx, cy, width, height)


def camera_spec(scene) -> CameraSpec:
    """The scene camera as it is now, as an OpenCV camera."""
    cam = scene.camera
    if cam is None or cam.type != "CAMERA":
        raise ComposeError(f"scene {scene.name!r} has no camera; compose a bin first (it adds one) or set the scene camera")
    T_world_blcam = _rigid(bl_build.from_matrix(cam.matrix_world))
    T_world_cam = T_world_blcam @ frames.invert(frames.T_BLENDERCAM_OPENCV)
    return CameraSpec(intrinsics_from_camera(cam.data, scene.render), T_world_cam, None, cam.data.clip_start, cam.data.clip_end)


def _rigid(T: np.ndarray) -> np.ndarray:
    """The rotation and translation of a 4x4 matrix, scale and shear removed."""
    u, _, vt = np.linalg.svd(T[:3, :3])
    R = u @ vt
    if np.linalg.det(R) < 0:
        R = u @ np.diag([1.0, 1.0, -1.0]) @ vt
    return frames.make_transform(R, T[:3, 3])


def _mesh_arrays(obj, depsgraph):
    """Triangles of an object's evaluated mesh, in its own frame."""
    evaluated = obj.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    try:
        mesh.calc_loop_triangles()
        verts = np.empty(len(mesh.vertices) * 3)
        mesh.vertices.foreach_get("co", verts)
        tris = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int64)
        mesh.loop_triangles.foreach_get("vertices", tris)
    finally:
        evaluated.to_mesh_clear()
    return verts.reshape(-1, 3), tris.reshape(-1, 3)


@dataclass
class ComposedScene:
    """A composed collection read back: bodies for the rays, object instances, categories, the carrier floor."""

    bodies: list  # (instance id, vertices, faces, T_world)
    instances: list  # InstanceSpec of library objects (rigid T_world_obj)
    categories: dict
    objects_by_id: dict  # instance id -> Blender object
    floor_z: float
    carrier_id: int
    warnings: list = field(default_factory=list)


def read_composed(collection, depsgraph) -> ComposedScene:
    """Every visible mesh in ``collection`` as it is now; duplicates and untagged meshes get fresh instance ids."""
    meshes = sorted((o for o in collection.all_objects if o.type == "MESH" and not o.hide_render), key=lambda o: o.name)
    tagged = [int(o[INSTANCE_PROP]) for o in meshes if o.get(INSTANCE_PROP) is not None]
    next_id = max(tagged, default=0) + 1
    used, bodies, instances, categories, by_id, warnings = set(), [], [], {}, {}, []
    floor_z, carrier_id = -np.inf, -1
    for obj in meshes:
        iid = obj.get(INSTANCE_PROP)
        if iid is None or int(iid) in used:
            iid, next_id = next_id, next_id + 1
        iid = int(iid)
        used.add(iid)
        category = obj.get(CATEGORY_PROP) or ("object" if obj.get(OBJECT_ID_PROP) else "obstacle")
        verts, faces = _mesh_arrays(obj, depsgraph)
        if not len(faces):
            continue
        T = bl_build.from_matrix(obj.matrix_world)
        bodies.append((iid, verts, faces, T))
        categories[iid], by_id[iid] = category, obj
        if category == "carrier":
            floor_z, carrier_id = float(frames.transform_points(T, [[0.0, 0.0, float(obj.get(FLOOR_Z_PROP, 0.0))]])[0, 2]), iid
        if category == "object" and obj.get(OBJECT_ID_PROP):
            rigid = _rigid(T)
            if np.abs(T[:3, :3] - rigid[:3, :3]).max() > SCALE_TOLERANCE:
                warnings.append(f"{obj.name} is scaled; its library grasps are for the unscaled object (apply no scale to library objects)")
            instances.append(InstanceSpec(iid, "object", str(obj[OBJECT_ID_PROP]), str(obj[OBJECT_ID_PROP]), 0, verts, faces, rigid))
    if not bodies:
        raise ComposeError(f"collection {collection.name!r} holds no visible mesh; compose a bin first")
    return ComposedScene(bodies, instances, categories, by_id, floor_z, carrier_id, warnings)


def _ground_is_flat(bodies) -> bool:
    for iid, verts, _, T in bodies:
        if iid == 0:
            z = frames.transform_points(T, verts)[:, 2]
            return bool(np.ptp(z) < 1e-9)
    return False


@dataclass(frozen=True)
class _LibraryObject:
    grasps: object
    gripper: dict


@dataclass
class ReachabilityResult:
    objects: int
    grasps: int
    reachable: int
    reasons: Counter
    warnings: list


def check_reachability(collection, config: SceneConfig, scene=None) -> ReachabilityResult:
    """Check every library grasp of every object in ``collection`` at its current pose; store
    ``{grasp_id: reason or None}`` as JSON in each object's ``bingrasp_reachability``."""
    from .bl_raycast import SceneRays

    scene = scene or bpy.context.scene
    camera = camera_spec(scene)
    with bpy.context.temp_override(scene=scene, view_layer=scene.view_layers[0]):
        bpy.context.view_layer.update()
        composed = read_composed(collection, bpy.context.evaluated_depsgraph_get())
    if not composed.instances:
        raise ComposeError(
            f"collection {collection.name!r} holds no library object (objects carry '{OBJECT_ID_PROP}'); compose a bin first"
        )
    blocks = config.packaging.blocks_grasps
    transparent = [] if blocks else [i for i, c in composed.categories.items() if c == "packaging"]
    rays = SceneRays(composed.bodies, transparent_ids=transparent, ground_id=0 if _ground_is_flat(composed.bodies) else None)
    visible = observe(rays, camera, [_IdOnly(i) for i in composed.categories if i != 0]).visible_ids
    warnings = list(composed.warnings)
    by_library: dict = {}
    for inst in composed.instances:
        by_library.setdefault(composed.objects_by_id[inst.instance_id].get(LIBRARY_PROP, ""), []).append(inst)
    results: dict = {}
    for root, instances in by_library.items():
        try:
            library = GraspLibrary(root)
        except LibraryError as err:
            warnings.append(f"{', '.join(composed.objects_by_id[i.instance_id].name for i in instances)}: {err}")
            continue
        scene_objects = {}
        for object_id in sorted({i.object_id for i in instances}):
            try:
                doc = library.load_object(object_id)
                scene_objects[object_id] = _LibraryObject(grasp_arrays(doc), dict(doc.get("gripper") or {}))
            except LibraryError as err:
                warnings.append(str(err))
        records = reachability_records(
            config.reachability, scene_objects, instances, composed.categories, composed.floor_z, composed.carrier_id, camera, rays, visible
        )
        for rec in records:
            results.setdefault(rec["instance_id"], {})[rec["grasp_id"]] = rec["reason"]
    reasons = Counter()
    for iid, verdicts in results.items():
        composed.objects_by_id[iid][REACHABILITY_PROP] = json.dumps(verdicts)
        reasons.update(r or "reachable" for r in verdicts.values())
    n = sum(reasons.values())
    return ReachabilityResult(len(results), n, reasons.get("reachable", 0), reasons, warnings)


@dataclass(frozen=True)
class _IdOnly:
    instance_id: int


# ------------------------------------------------------------------ rendering
def render_preview(scene, render: RenderConfig, seed: int, path: Path | None = None, percentage: int = 100):
    """Render the scene camera's view once to ``path`` (default: Blender's temp folder) into the image "BinGrasp Preview"."""
    if scene.camera is None:
        raise ComposeError(f"scene {scene.name!r} has no camera; compose a bin first")
    if render.engine == "NONE":
        raise ComposeError(
            "the render settings make no picture (engine NONE, preset 'labels'); choose the preview, quick, final or eevee preset"
        )
    path = (
        Path(path) if path else Path(bpy.app.tempdir or tempfile.gettempdir()) / f"bingrasp_preview_{bpy.path.clean_name(scene.name)}.png"
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    old = scene.render.resolution_percentage
    try:
        scene.render.resolution_percentage = int(percentage)
        bl_render.configure(scene, render, seed)
        bl_render.render_rgb(scene, path)
    finally:
        scene.render.resolution_percentage = old
    image = bpy.data.images.get(PREVIEW_IMAGE_NAME)
    if image is None:
        image = bpy.data.images.load(str(path), check_existing=False)
        image.name = PREVIEW_IMAGE_NAME
    else:
        image.filepath = str(path)
        image.reload()
    return image


def preview_seed(run_seed: int, index: int) -> int:
    """The render seed scene ``index`` gets in a dataset (so the preview's noise matches)."""
    return seeding.derive_int_seed(run_seed, "scene", index)


# ------------------------------------------------------------------ datasets
@dataclass(frozen=True)
class StepOutcome:
    index: int
    status: str  # "written", "skipped" or "failed"
    message: str = ""


class DatasetJob:
    """Scenes ``start .. start + count - 1`` of a run written to ``out_dir``, one per :meth:`step`, exactly as
    headless/generate.py writes them (``prepare_run`` + ``generate_scene``), built in a scene of their own."""

    def __init__(self, config: SceneConfig, library_root, out_dir, seed: int, start: int, count: int, force: bool = False, warn=print):
        self.scene = bpy.data.scenes.new(WORK_SCENE_NAME)
        self.collection = f"{self.scene.name} objects"
        self.indices = list(range(int(start), int(start) + int(count)))
        self.position, self.force = 0, force
        self.counts = Counter()
        try:
            with self._override():
                self.ctx = prepare_run(
                    config,
                    library_root,
                    out_dir,
                    seed,
                    scene_count=int(start) + int(count),
                    reset_mode="collection",
                    warn=warn,
                    collection=self.collection,
                )
            self.ctx.store.sync_index()
        except BaseException:
            self.close()
            raise

    def _override(self):
        return bpy.context.temp_override(scene=self.scene, view_layer=self.scene.view_layers[0])

    @property
    def done(self) -> bool:
        return self.position >= len(self.indices)

    @property
    def fraction(self) -> float:
        return self.position / max(len(self.indices), 1)

    def step(self) -> StepOutcome:
        """Make the next scene (a failed scene is reported and the run goes on)."""
        index = self.indices[self.position]
        self.position += 1
        try:
            with self._override():
                result = generate_scene(self.ctx, index, force=self.force)
        except SceneRejected as err:
            outcome = StepOutcome(index, "failed", str(err))
        except Exception as err:  # a broken scene must not stop the batch
            outcome = StepOutcome(index, "failed", f"scene {index}: {type(err).__name__}: {err}")
        else:
            outcome = StepOutcome(
                index,
                "skipped" if result.skipped else "written",
                "complete, skipped" if result.skipped else f"{result.n_reachable}/{result.n_grasps} grasps reachable",
            )
        self.counts[outcome.status] += 1
        return outcome

    def close(self) -> None:
        """Remove the work scene and everything built in it."""
        coll = bpy.data.collections.get(self.collection)
        if coll is not None:
            bl_build.clear_scene(coll)
            bpy.data.collections.remove(coll)
        if self.scene is not None and self.scene.name in bpy.data.scenes:
            for obj in list(self.scene.collection.all_objects):
                if obj.get(bl_build.TAG):
                    bpy.data.objects.remove(obj, do_unlink=True)
            world = self.scene.world
            bpy.data.scenes.remove(self.scene)
            if world is not None and world.get(bl_build.TAG) and world.users == 0:
                bpy.data.worlds.remove(world)
        self.scene = None

    def summary(self) -> str:
        c = self.counts
        return f"{c['written']} scene(s) written, {c['skipped']} already complete, {c['failed']} failed -> {self.ctx.store.root}"
